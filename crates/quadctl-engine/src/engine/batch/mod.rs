//! The engine: the one loop of the joint RK4, for runs advanced together, one per lane of a lane
//! scalar ([`F64x4`], `F32x8`; [`quadctl_core::batch`]). The law and the plant are the laws' and
//! the plant's own kernels ([`quadctl_core::LaneLaw`], [`PlantLanes`]) at the lane type, so lane
//! `l` computes bit for bit what run `l` computes alone — the observers see the same
//! [`StepView`]s and the same guard stops the run at the same step — and a campaign gives
//! identical outputs with either engine (tested); the batch is only faster. At width 1
//! (`Batch<f64>`, `Batch<f32>`) it is the run alone: [`Simulation::run`] is `Batch<f64>` of one
//! run, and `Batch<f32>`/`Batch<F32x8>` is the `f32` engine.
//!
//! What the lanes share: the references (so `q_d`, `ω_d`, `z_d` and the NN hidden layer are
//! computed once per batch), the step, the horizon, the tick and the kinds of switching element.
//! What is per lane: plant parameters, initial state, disturbances, gains, guards, sensors (each
//! run its own noise stream, bias, quantisation, latency and oversampling, by the scalar
//! `Sensors`) and actuators (rotor limits, saturation policy, motor lag, by the scalar mixer).
//! Both loops of the errata run in lock step: the sampled-data loop (a controller tick every
//! `steps_per_tick` plant steps) and the paper's continuous-time loop (module `continuous`: the law
//! inside the joint RK4). Runs that do not fit one batch (another law, reference, step or
//! horizon) run in batches of their own; [`batchable`] says why.

// Lane loops index several arrays in lock step; an index is clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use std::convert::Infallible;
use std::rc::Rc;
use std::time::Instant;

use nalgebra::{ComplexField, Vector3};
use quadctl_core::baseline::FullReference;
use quadctl_core::batch::{MAX_LANES, tick_lanes_to};
use quadctl_core::ode::{OdeState, Stage, rk4_step_in_place};
use quadctl_core::ofb::OutputMeasurement;
use quadctl_core::scalar::{
    F64x4, Lane, Mask, all, c, finite, gather, lane, mask_lane, to_f64, v3,
};
use quadctl_core::{Command, LaneLaw, PerLane, Quat};

use crate::error::{SimErrorKind, Which};
use crate::lane_law::{
    EngineLaw, LaneInput, OfbLaw, PoseLaw, RiseLaw, StatelessBaseline, engine_law,
};
use crate::law::{AnyLaw, CommonDiag, SensorReading};
use crate::plant::{DisturbanceValue, PlantLanes, PlantState};
use crate::reference::{AltitudeReference, AltitudeSample, AttitudeReference, full_reference};
use crate::runner::{
    JointState, Mode, Observer, RunOutcome, Simulation, StartView, StepView, divergence,
    e0_flip_check,
};
use crate::sensors::{NoiseDraw, Sensors};
use quadctl_core::position::FlatSample;

mod continuous;
mod copies;
mod law_call;
mod law_run;
mod lockstep;
mod plant_step;
mod signals;

pub use copies::EngineLane;
use law_call::At;
use law_run::{LaneOutcome, LawLanes, LawRun};
use lockstep::{Exo, Lockstep, reference};
use signals::{LaneDisturbances, RefTable, ref_table};

/// Lanes per `f64` batch ([`F64x4`]): four `f64` fill one AVX register (two SSE2 registers).
pub const LANES: usize = 4;

use crate::lane_law::Elem;

/// Why a set of runs cannot share a batch (the first reason found).
pub fn batchable(sims: &[Simulation]) -> Result<(), &'static str> {
    let Some(s0) = sims.first() else {
        return Err("no runs");
    };
    for s in sims {
        if core::mem::discriminant(&s.controller) != core::mem::discriminant(&s0.controller) {
            return Err("runs differ in controller.kind");
        }
        if s.mode != s0.mode || s.step != s0.step {
            return Err(
                "runs differ in sim.step_s, sim.t_final_s, controller.mode or controller.rate_hz",
            );
        }
        let spec = |s: &Simulation| s.trajectory.as_deref().map(|t| t.spec().clone());
        if s.attitude_ref != s0.attitude_ref
            || s.altitude_ref != s0.altitude_ref
            || spec(s) != spec(s0)
        {
            return Err("runs differ in the reference");
        }
        if s.plant.params.model != s0.plant.params.model {
            return Err("runs differ in plant.model");
        }
    }
    if let AnyLaw::Xian2015Ofb(law0) = &s0.controller {
        for s in sims {
            if let AnyLaw::Xian2015Ofb(c) = &s.controller {
                quadctl_core::batch::compatible(law0, c).map_err(|e| e.field())?;
            }
        }
    }
    Ok(())
}

/// The law of a batch (every run flies the same law; gains, guards and states are per lane):
/// each attitude law of the registry, and every full-pose law.
macro_rules! any_engine_law {
    ([] [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        $pose:tt) => {
        enum AnyEngineLaw<S: Lane> {
            $($v(engine_law!($class, $law, $params, S)),)*
            /// Every full-pose law (one loop for them all).
            Pose(PoseLaw<S>),
        }

        impl<S: Lane> AnyEngineLaw<S> {
            fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
                Ok(match sims[0].controller {
                    $(AnyLaw::$v(_) => AnyEngineLaw::$v(EngineLaw::new(sims)?),)*
                    _ => AnyEngineLaw::Pose(EngineLaw::new(sims)?),
                })
            }
        }
    };
}
quadctl_core::for_each_law!(any_engine_law!);

/// What the lock-step plant step integrates: the plant per lane and the shared `q_d` of (7).
#[derive(Clone, Copy)]
struct World<S: Lane> {
    plant: PlantState<S>,
    q_d: Quat<Elem<S>>,
    /// Rotor thrusts of lagging motors (N; unused without motor lag), per lane.
    motors: [S; 4],
}

impl<S: Lane> OdeState<S> for World<S> {
    #[inline(always)]
    fn add_scaled(&self, k: S, d: &Self) -> Self {
        Self {
            plant: self.plant.add_scaled(k, &d.plant),
            // `k` is the step's splat: lane 0 is the scalar step.
            q_d: self.q_d.add_scaled(lane(k, 0), &d.q_d),
            motors: core::array::from_fn(|i| self.motors[i] + k * d.motors[i]),
        }
    }
}

/// `f` itself: a stage closure given a name, still always inlined (an attribute is allowed on a
/// closure passed as an argument, not on one bound by `let`).
#[inline(always)]
fn world_stage<S: Lane, F: Fn(Stage, &World<S>, &mut World<S>) -> Result<(), Infallible>>(
    f: F,
) -> F {
    f
}

/// Per lane: inside the bounds of [`divergence`] (finite lanes; the scalar test runs only for a
/// lane outside, to name the quantity).
#[inline(always)]
fn inside_bounds<S: Lane>(x: &PlantState<S>) -> Mask<S> {
    use crate::runner::{DIVERGENCE_OMEGA_RAD_S, DIVERGENCE_POSITION_M, DIVERGENCE_SPEED_M_S};
    let a = |v: S| v.simd_abs();
    let pos = a(x.z_m).simd_max(a(x.xy_m[0])).simd_max(a(x.xy_m[1]));
    let vel = a(x.zdot_m_s)
        .simd_max(a(x.xy_dot_m_s[0]))
        .simd_max(a(x.xy_dot_m_s[1]));
    let w = &x.omega_rad_s;
    let w = a(w.x).simd_max(a(w.y)).simd_max(a(w.z));
    pos.simd_le(c(DIVERGENCE_POSITION_M))
        & vel.simd_le(c(DIVERGENCE_SPEED_M_S))
        & w.simd_le(c(DIVERGENCE_OMEGA_RAD_S))
}

/// What one lane's observer is shown: the joint state and the input, diagnostics,
/// held signs, command and commanded rotor thrusts of the last tick, and the disturbance.
/// The details (`input`, `diag`, `dist`) are extracted only where an observer reads them
/// ([`Observer::reads_details`]).
struct LaneView {
    state: JointState,
    input: SensorReading,
    diag: CommonDiag,
    hold: [f64; 4],
    command: Command<f64>,
    rotor_cmd: ([f64; 4], bool),
    dist: DisturbanceValue,
}

/// What the last evaluation of the law leaves for the views' details (the lanes' input and
/// diagnostics, extracted per lane only at the steps where an observer reads them).
struct Details<S: Lane> {
    r64: FullReference<f64>,
    /// The plant at the evaluation (the true ω and ż of the input).
    plant: PlantState<S>,
    /// Each lane's measurement (`None`: ideal sensors, which measure the plant itself).
    meas: Option<[OutputMeasurement<f64>; MAX_LANES]>,
}

/// Up to `S::LANES` batchable runs (see [`batchable`]) in lock step, one per lane of `S`:
/// [`F64x4`] (the default) or `F32x8` (the plant, the law and its state in `f32`, as a flight
/// computer runs the law; the exogenous signals, sensors and mixer in f64, rounded to f32).
/// Width 1 (`Batch<f64>`, `Batch<f32>`) is the scalar run of the same code, so an `f32` campaign
/// has scalar runs to be bit-identical to.
pub struct Batch<S: Lane = F64x4> {
    sims: Vec<Simulation>,
    law: AnyEngineLaw<S>,
    plant: PlantLanes<S>,
    dist: LaneDisturbances<S>,
}

/// A value of the simulator (`f64`) in the batch's precision.
#[inline(always)]
fn to_elem<S: Lane>(x: f64) -> Elem<S> {
    c(x)
}

impl<S: Lane> Batch<S> {
    /// Gathers one to `S::LANES` runs; `None` with the reason when they cannot share a batch.
    pub fn new(runs: &[Simulation]) -> Result<Self, &'static str> {
        if runs.is_empty() || runs.len() > S::LANES {
            return Err("a batch takes from one run up to its lane count");
        }
        batchable(runs)?;
        let law = AnyEngineLaw::new(runs)?;
        let params: Vec<&crate::plant::PlantParams> =
            runs.iter().map(|s| &s.plant.params).collect();
        Ok(Self {
            dist: LaneDisturbances::new(runs),
            plant: PlantLanes::gather(&params),
            sims: runs.to_vec(),
            law,
        })
    }
}

impl<S: EngineLane> Batch<S> {
    /// Runs every lane to `t_final_s` or to its first guard, with one observer per run
    /// (`obs.len()` must equal the number of runs given to [`Batch::new`]). Uses AVX2 where
    /// the CPU has it (detected at run time; the results are the same bits either way, since
    /// no operation is fused or reordered).
    pub fn run<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        S::run_dyn(self, &mut erased(obs), false)
    }

    /// [`Batch::run`] built for the target's baseline instruction set (SSE2 on x86-64),
    /// whatever the CPU supports; tested to give the same bits.
    pub fn run_portable<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        S::run_dyn(self, &mut erased(obs), true)
    }
}

/// The observers behind `&mut dyn Observer`, for the one compiled loop.
fn erased<O: Observer>(obs: &mut [O]) -> Vec<&mut dyn Observer> {
    obs.iter_mut().map(|o| o as &mut dyn Observer).collect()
}

impl<S: Lane> Batch<S> {
    /// The lock-step loop with law `law` (`AVX2`: in the loop's AVX2 copy, see
    /// `Lanes::plant_step`).
    #[inline(always)]
    fn fly<const AVX2: bool, O: Observer>(
        &self,
        law: &mut dyn LawRun<S>,
        obs: &mut [O],
    ) -> Vec<RunOutcome> {
        assert_eq!(obs.len(), self.sims.len(), "one observer per run");
        let start = Instant::now();
        let s0 = &self.sims[0];
        let n = s0.step_count();
        for (o, sim) in obs.iter_mut().zip(&self.sims) {
            o.on_start(&StartView { sim, steps: n });
        }
        law.begin();
        let mut run = Lockstep::start(self, law);
        run.steps::<AVX2, O>(n, s0.mode, obs);
        let run = run.base;
        // A run stopped early counts its remaining steps: the count ends at the runs' nominal
        // steps (what a progress bar's length is).
        crate::progress::add(n * self.sims.len() as u64 - run.counted);
        let per_run = start.elapsed().as_secs_f64() / self.sims.len() as f64;
        let outs: Vec<RunOutcome> = run
            .out
            .into_iter()
            .map(|o| match o {
                Some(mut o) => {
                    o.integrate_seconds = per_run;
                    o
                }
                None => RunOutcome::completed(n, run.h, per_run),
            })
            .collect();
        for (o, outcome) in obs.iter_mut().zip(&outs) {
            o.on_finish(outcome);
        }
        outs
    }

    /// The flat reference at `t` of the runs' position trajectory (the origin, held, without
    /// one: the attitude laws do not read it).
    #[inline(always)]
    fn flat(&self, t: f64) -> FlatSample<Elem<S>> {
        match &self.sims[0].trajectory {
            Some(tr) => tr.at(t).map(to_elem::<S>),
            None => FlatSample::hover(Vector3::zeros(), c(0.0)),
        }
    }

    #[inline(always)]
    fn exo(&self, t: f64) -> Exo<S> {
        let s0 = &self.sims[0];
        Exo {
            rates: s0.attitude_ref.rates(t),
            alt: s0.altitude_ref.at(t),
            dist: self.dist.at(t),
        }
    }
}

/// One lane's wrench on the plant and its motors' rate.
type Actuated = (Command<f64>, [f64; 4]);

/// The true attitude and altitude as a measurement (what ideal sensors give).
fn exact(plant: &PlantState) -> OutputMeasurement<f64> {
    OutputMeasurement {
        q: plant.q,
        z_m: plant.z_m,
    }
}

/// What lane `l` knows at an instant: its measurement, the true state and the reference.
fn truth(
    meas: OutputMeasurement<f64>,
    plant: &PlantState,
    q_d: &Quat<f64>,
    ex: &(Vector3<f64>, Vector3<f64>),
    alt: &AltitudeSample,
) -> SensorReading {
    SensorReading::new(meas, plant, full_reference(q_d, &ex.0, &ex.1, alt))
}

/// The lanes' measurements `m[l]`, `l < S::LANES`, as one lane value.
#[inline(always)]
fn gather_measurement<S: Lane>(m: &[OutputMeasurement<f64>; MAX_LANES]) -> OutputMeasurement<S> {
    OutputMeasurement {
        q: Quat {
            w: gather(|l| to_elem::<S>(m[l].q.w)),
            v: v3(|i| gather(|l| to_elem::<S>(m[l].q.v[i]))),
        },
        z_m: gather(|l| to_elem::<S>(m[l].z_m)),
    }
}

/// The lanes' plant states `f(l)`, `l < S::LANES`.
fn gather_plant<S: Lane>(f: impl Fn(usize) -> PlantState) -> PlantState<S> {
    let x0: Vec<PlantState> = (0..S::LANES).map(f).collect();
    PlantState {
        q: Quat {
            w: gather(|l| to_elem::<S>(x0[l].q.w)),
            v: Vector3::from_fn(|i, _| gather(|l| to_elem::<S>(x0[l].q.v[i]))),
        },
        omega_rad_s: Vector3::from_fn(|i, _| gather(|l| to_elem::<S>(x0[l].omega_rad_s[i]))),
        z_m: gather(|l| to_elem::<S>(x0[l].z_m)),
        zdot_m_s: gather(|l| to_elem::<S>(x0[l].zdot_m_s)),
        xy_m: core::array::from_fn(|i| gather(|l| to_elem::<S>(x0[l].xy_m[i]))),
        xy_dot_m_s: core::array::from_fn(|i| gather(|l| to_elem::<S>(x0[l].xy_dot_m_s[i]))),
    }
}

/// The first measurement of a lane: one noise draw on its initial state (the
/// draw is returned too: in continuous mode it is step 0's).
fn first_measurement<S: Lane>(
    sn: &mut Sensors,
    pl: &PlantState<Elem<S>>,
) -> (OutputMeasurement<Elem<S>>, NoiseDraw) {
    let p64 = pl.map(to_f64);
    let noise = sn.draw();
    let m = sn.corrupt(&p64.q, p64.z_m, &noise);
    let m = OutputMeasurement {
        q: m.q.map(to_elem::<S>),
        z_m: to_elem::<S>(m.z_m),
    };
    (m, noise)
}

impl LaneView {
    /// The diagnostics of no evaluation (zero errors, identity attitude error).
    fn zero_diag() -> CommonDiag {
        CommonDiag {
            e_q: Quat::identity(),
            e_z_m: 0.0,
            n_hat: Vector3::zeros(),
            u_eq_n: 0.0,
            tilt: 1.0,
            e_f: Vector3::zeros(),
            r_f: Vector3::zeros(),
            e_fz: 0.0,
            r_fz: 0.0,
            pose: None,
        }
    }

    /// A lane's view at t = 0, before its first tick.
    fn at_start(state: JointState, input: SensorReading) -> Self {
        LaneView {
            state,
            input,
            // Replaced at the first tick (k = 0), before anything is observed.
            diag: Self::zero_diag(),
            hold: [0.0; 4],
            command: Command::zero(),
            rotor_cmd: ([0.0; 4], false),
            dist: DisturbanceValue {
                torque_nm: Vector3::zeros(),
                force_z_n: 0.0,
            },
        }
    }
}
