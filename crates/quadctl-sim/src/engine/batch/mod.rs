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

use std::cell::RefCell;
use std::convert::Infallible;
use std::rc::Rc;
use std::time::Instant;

use nalgebra::{ComplexField, Vector3};
use quadctl_core::baseline::FullReference;
use quadctl_core::baseline::geometric::{GeometricParams, GeometricSo3};
use quadctl_core::baseline::pd::{PdFullState, PdParams};
use quadctl_core::batch::{MAX_LANES, tick_lanes_to};
use quadctl_core::ode::{OdeState, Stage, rk4_step_in_place};
use quadctl_core::ofb::OutputMeasurement;
use quadctl_core::scalar::{
    F64x4, Lane, Mask, all, c, finite, gather, lane, mask_lane, to_f64, v3,
};
use quadctl_core::{Command, LaneLaw, PerLane, Quat};

use crate::disturbance::Signal;
use crate::error::{SimErrorKind, Which};
use crate::lane_law::{BatchLaw, LaneInput, OfbLaw, PoseLaw, RiseLaw, StatelessBaseline};
use crate::law::{AnyLaw, CommonDiag, Truth};
use crate::plant::{DisturbanceValue, PlantLanes, PlantState};
use crate::reference::{
    AltitudeRef, AltitudeReference, AltitudeSample, AttitudeRef, AttitudeReference, full_reference,
};
use crate::runner::{
    JointState, Mode, Observer, RunOutcome, Simulation, StartView, StepView, divergence,
    e0_flip_check,
};
use crate::sensors::{NoiseDraw, Sensors};
use quadctl_core::position::FlatSample;

mod continuous;

/// Lanes per `f64` batch ([`F64x4`]): four `f64` fill one AVX register (two SSE2 registers).
pub const LANES: usize = 4;

use crate::lane_law::E;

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

/// The law of a batch (every run flies the same law; gains, guards and states are per lane).
enum LawBatch<S: Lane> {
    Ofb(OfbLaw<S>),
    Pd(StatelessBaseline<S, PdParams<S>, PdFullState<E<S>>>),
    Geometric(StatelessBaseline<S, GeometricParams<S>, GeometricSo3<E<S>>>),
    Rise(RiseLaw<S>),
    /// Every full-pose law (one loop for them all).
    Pose(PoseLaw<S>),
}

impl<S: Lane> LawBatch<S> {
    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        Ok(match sims[0].controller {
            AnyLaw::Xian2015Ofb(_) => LawBatch::Ofb(BatchLaw::new(sims)?),
            AnyLaw::PdFullState(_) => LawBatch::Pd(BatchLaw::new(sims)?),
            AnyLaw::GeometricSo3(_) => LawBatch::Geometric(BatchLaw::new(sims)?),
            AnyLaw::RiseFullState(_) => LawBatch::Rise(BatchLaw::new(sims)?),
            AnyLaw::PositionOfb(_)
            | AnyLaw::PositionPd(_)
            | AnyLaw::PositionGeometric(_)
            | AnyLaw::PositionRise(_)
            | AnyLaw::LeeSe3(_)
            | AnyLaw::Px4Cascade(_) => LawBatch::Pose(BatchLaw::new(sims)?),
        })
    }
}

/// What the lock-step plant step integrates: the plant per lane and the shared `q_d` of (7).
#[derive(Clone, Copy)]
struct World<S: Lane> {
    plant: PlantState<S>,
    q_d: Quat<E<S>>,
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

/// The disturbances of (92) for all lanes, each lane's channel `offset + amplitude·sin(ωt + φ)`
/// (a zero channel has amplitude and offset 0: `0 + 0·sin = +0`, the scalar's 0), the scalar
/// [`crate::disturbance::Disturbances::at`]'s operations. A channel whose frequency and phase
/// are the same in every lane takes one `sin` for the batch (and channels that share them, one
/// between them); otherwise each lane evaluates its own.
#[derive(Clone, Copy)]
struct DistL<S> {
    /// `(ω, φ)` per channel (torque 1–3, force) and lane.
    wave: [[(f64, f64); MAX_LANES]; 4],
    /// Whether the channel's `(ω, φ)` is the same in every lane.
    shared: [bool; 4],
    amplitude: [S; 4],
    offset: [S; 4],
}

impl<S: Lane> DistL<S> {
    fn new(sims: &[Simulation]) -> Self {
        let mut wave = [[(0.0, 0.0); MAX_LANES]; 4];
        let mut amp = [[0.0; MAX_LANES]; 4];
        let mut off = [[0.0; MAX_LANES]; 4];
        for ch in 0..4 {
            // Padding lanes repeat the last run, as everywhere in the batch (a wave shared by
            // the runs stays shared, one `sin` for the batch, in a partial batch too).
            for l in 0..S::LANES {
                let s = &sims[l.min(sims.len() - 1)];
                if let Signal::Sinusoid {
                    amplitude,
                    freq_rad_s,
                    phase_rad,
                    offset,
                } = *s.disturbances.channels()[ch]
                {
                    wave[ch][l] = (freq_rad_s, phase_rad);
                    amp[ch][l] = amplitude;
                    off[ch][l] = offset;
                }
            }
        }
        let n = S::LANES;
        Self {
            wave,
            shared: core::array::from_fn(|ch| wave[ch][..n].iter().all(|w| *w == wave[ch][0])),
            amplitude: core::array::from_fn(|ch| gather(|l| c(amp[ch][l]))),
            offset: core::array::from_fn(|ch| gather(|l| c(off[ch][l]))),
        }
    }

    #[inline(always)]
    fn at(&self, t: f64) -> (Vector3<S>, S) {
        self.at_known(t, None)
    }

    /// [`DistL::at`] given `known = (wave, sin(ω t + φ))` of one wave (`sin` in `f64`, the
    /// value `at` computes): a shared channel of that wave takes it instead of a `sin`.
    #[inline(always)]
    fn at_known(&self, t: f64, known: Option<((f64, f64), f64)>) -> (Vector3<S>, S) {
        let sin = |(f, p): (f64, f64)| -> E<S> { c((f * t + p).sin()) };
        let mut memo: Option<((f64, f64), S)> = known.map(|(w, s)| (w, S::splat(c::<E<S>>(s))));
        let mut v = [S::zero(); 4];
        for ch in 0..4 {
            let sn = if self.shared[ch] {
                let w = self.wave[ch][0];
                match memo {
                    Some((m, sn)) if m == w => sn,
                    _ => {
                        let sn = S::splat(sin(w));
                        memo = Some((w, sn));
                        sn
                    }
                }
            } else {
                gather(|l| sin(self.wave[ch][l]))
            };
            v[ch] = self.offset[ch] + self.amplitude[ch] * sn;
        }
        (Vector3::new(v[0], v[1], v[2]), v[3])
    }
}

/// The shared exogenous signals at one instant (the simulator's `f64`): `ω_d`, `ω̇_d` of (7), the
/// altitude reference and `sin(ω t + φ)` of the table's disturbance wave.
#[derive(Clone, Copy)]
struct RefAt {
    rates: (Vector3<f64>, Vector3<f64>),
    alt: AltitudeSample,
    sin: f64,
}

/// [`RefAt`] at every step `k·h` (`full[k]`, `k = 0..=n`) and half step `k·h + h/2` (`half[k]`,
/// `k < n`) of a horizon, the instants a lock-step run evaluates them at, by the same
/// expressions. Every batch of a campaign flies the same reference on the same grid, so the
/// table is computed once per thread and reused while the reference, step and horizon are the
/// same.
struct RefTable {
    key: (AttitudeRef, AltitudeRef, u64, u64),
    /// The disturbance wave `(ω, φ)` whose `sin` the table holds.
    wave: (f64, f64),
    full: Vec<RefAt>,
    half: Vec<RefAt>,
}

/// The longest horizon (steps) a [`RefTable`] covers (about 16 MB); longer runs evaluate the
/// signals at each step.
const REF_TABLE_MAX_STEPS: u64 = 100_000;

thread_local! {
    static REF_TABLE: RefCell<Option<Rc<RefTable>>> = const { RefCell::new(None) };
}

/// This thread's [`RefTable`] for `s0`'s reference over `n` steps of `h` (built, replacing the
/// last one, when it is another), with the `sin` of the first wave shared by `dist`'s lanes.
fn ref_table<S: Lane>(s0: &Simulation, n: u64, h: f64, dist: &DistL<S>) -> Option<Rc<RefTable>> {
    // A run alone (width 1) evaluates the signals at each step: the table pays off only when
    // the batches of a campaign share it.
    if n > REF_TABLE_MAX_STEPS || S::LANES == 1 {
        return None;
    }
    let key = (s0.attitude_ref, s0.altitude_ref, h.to_bits(), n);
    REF_TABLE.with(|cell| {
        let mut cell = cell.borrow_mut();
        if let Some(t) = cell.as_ref().filter(|t| t.key == key) {
            return Some(t.clone());
        }
        let wave = (0..4)
            .find(|ch| dist.shared[*ch])
            .map_or((0.0, 0.0), |ch| dist.wave[ch][0]);
        let at = |t: f64| RefAt {
            rates: s0.attitude_ref.rates(t),
            alt: s0.altitude_ref.at(t),
            sin: (wave.0 * t + wave.1).sin(),
        };
        let full = (0..=n).map(|k| at(k as f64 * h)).collect();
        let half = (0..n)
            .map(|k| {
                let t = k as f64 * h;
                at(t + 0.5 * h)
            })
            .collect();
        let table = Rc::new(RefTable {
            key,
            wave,
            full,
            half,
        });
        *cell = Some(table.clone());
        Some(table)
    })
}

/// What one lane's observer is shown: the joint state and the input, diagnostics,
/// held signs, command and commanded rotor thrusts of the last tick, and the disturbance.
/// The details (`input`, `diag`, `dist`) are extracted only where an observer reads them
/// ([`Observer::reads_details`]).
struct LaneView {
    state: JointState,
    input: Truth,
    diag: CommonDiag,
    hold: [f64; 4],
    command: Command<f64>,
    rotor_cmd: ([f64; 4], bool),
    dist: DisturbanceValue,
}

/// What the last evaluation of the law leaves for the views' details (the lanes' input and
/// diagnostics, extracted per lane only at the steps where an observer reads them).
struct Details<S: Lane, L: BatchLaw<S>> {
    before: L::Before,
    diag: <L::K as LaneLaw<S>>::Diag,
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
    law: LawBatch<S>,
    plant: PlantLanes<S>,
    dist: DistL<S>,
}

/// A value of the simulator (`f64`) in the batch's precision.
#[inline(always)]
fn e<S: Lane>(x: f64) -> E<S> {
    c(x)
}

impl<S: Lane> Batch<S> {
    /// Gathers one to `S::LANES` runs; `None` with the reason when they cannot share a batch.
    pub fn new(runs: &[Simulation]) -> Result<Self, &'static str> {
        if runs.is_empty() || runs.len() > S::LANES {
            return Err("a batch takes from one run up to its lane count");
        }
        batchable(runs)?;
        let law = LawBatch::new(runs)?;
        let params: Vec<&crate::plant::PlantParams> =
            runs.iter().map(|s| &s.plant.params).collect();
        Ok(Self {
            dist: DistL::new(runs),
            plant: PlantLanes::gather(&params),
            sims: runs.to_vec(),
            law,
        })
    }

    super::isa_dispatch! {
        /// The loop with the observers `O` inlined (called only by [`EngineLane::run_dyn`]).
        (&mut [O]) -> Vec<RunOutcome>
    }
}

/// The exogenous signals at one instant: `ω_d`, `ω̇_d` of (7) and the altitude reference (the
/// simulator's `f64`), and the disturbance per lane.
#[derive(Clone, Copy)]
struct Exo<S> {
    rates: (Vector3<f64>, Vector3<f64>),
    alt: AltitudeSample,
    dist: (Vector3<S>, S),
}

/// One evaluation of a batch's law, as [`Lockstep::take`] reads it: each lane's error, the
/// law's state before it, diagnostics, held terms and command, and the reference it saw.
struct Evaluation<'a, S: Lane, L: BatchLaw<S>> {
    error: &'a [Option<quadctl_core::ControlError>; MAX_LANES],
    /// The plant state the law was evaluated at (`None`: the lanes' plant, `Lockstep::x`).
    plant: Option<&'a PlantState<S>>,
    before: &'a L::Before,
    diag: &'a <L::K as LaneLaw<S>>::Diag,
    hold: &'a <L::K as LaneLaw<S>>::Hold,
    command: &'a Command<S>,
    r64: &'a FullReference<f64>,
}

/// A lock-step run between two steps: the lanes' states and what their observers are shown.
struct Lockstep<'a, S: Lane, L: BatchLaw<S>> {
    b: &'a Batch<S>,
    law: &'a L,
    h: f64,
    /// Lanes that have stopped (padding lanes from the start).
    dead: [bool; MAX_LANES],
    out: Vec<Option<RunOutcome>>,
    x: PlantState<S>,
    q_d: Quat<E<S>>,
    /// The law's state, and the tick's scratch and result (swapped with `xc` after a tick):
    /// boxed, so that a swap moves pointers, not over 1 KB of lanes.
    xc: Box<<L::K as LaneLaw<S>>::State>,
    xd: Box<<L::K as LaneLaw<S>>::State>,
    xs: Box<<L::K as LaneLaw<S>>::State>,
    xn: Box<<L::K as LaneLaw<S>>::State>,
    views: Vec<LaneView>,
    /// The last evaluation's details, and per lane whether its view holds them already. Kept
    /// only when an observer reads them before the next evaluation.
    details: Option<Details<S, L>>,
    fresh: [bool; MAX_LANES],
    e0_prev: Vec<Option<f64>>,
    held: Command<S>,
    /// Each run's sensors (noise stream, delay line, oversampling), one stream per run.
    sensors: Vec<Sensors>,
    /// Plant steps between oversampled sensor samples, per run (0: no oversampling).
    steps_per_sample: Vec<u64>,
    motors: [S; 4],
    /// Whether every run's actuators are ideal (the plant gets the law's wrench).
    ideal_actuators: bool,
    /// Per run: ideal sensors.
    ideal_sensors: Vec<bool>,
    /// Continuous mode: each run's noise draw of the current step, held over its stages.
    noise: Vec<NoiseDraw>,
    /// The shared signals on the step grid (`None`: evaluated at each step).
    refs: Option<Rc<RefTable>>,
    /// Lane-steps counted into [`crate::progress`] so far.
    counted: u64,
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

/// The lane types of the engine: `f64`, `f32` (width 1), [`F64x4`] and `F32x8`. Each has the
/// loop compiled once, in this crate, for observers behind `&mut dyn Observer` (see
/// `isa_dispatch`): [`Batch::run`] from any crate calls that copy.
pub trait EngineLane: Lane {
    /// The loop over `b`'s lanes (`portable`: without AVX2).
    #[doc(hidden)]
    fn run_dyn(b: &Batch<Self>, obs: &mut [&mut dyn Observer], portable: bool) -> Vec<RunOutcome>;
}

macro_rules! engine_lane {
    ($($t:ty),*) => {$(
        impl EngineLane for $t {
            fn run_dyn(
                b: &Batch<Self>,
                obs: &mut [&mut dyn Observer],
                portable: bool,
            ) -> Vec<RunOutcome> {
                if portable {
                    b.run_portable_static(obs)
                } else {
                    b.run_static(obs)
                }
            }
        }
    )*};
}
engine_lane!(f64, f32, F64x4, quadctl_core::scalar::F32x8);

impl<S: Lane> Batch<S> {
    #[inline(always)]
    fn run_impl<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        match &self.law {
            LawBatch::Ofb(l) => self.fly(l, obs),
            LawBatch::Pd(l) => self.fly(l, obs),
            LawBatch::Geometric(l) => self.fly(l, obs),
            LawBatch::Rise(l) => self.fly(l, obs),
            LawBatch::Pose(l) => self.fly(l, obs),
        }
    }

    /// The lock-step loop with law `law`.
    #[inline(always)]
    fn fly<L: BatchLaw<S>, O: Observer>(&self, law: &L, obs: &mut [O]) -> Vec<RunOutcome> {
        assert_eq!(obs.len(), self.sims.len(), "one observer per run");
        let start = Instant::now();
        let s0 = &self.sims[0];
        let n = s0.step_count();
        for (o, sim) in obs.iter_mut().zip(&self.sims) {
            o.on_start(&StartView { sim, steps: n });
        }
        law.begin();
        let mut run = Lockstep::start(self, law);
        run.steps(n, s0.mode, obs);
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
    fn flat(&self, t: f64) -> FlatSample<E<S>> {
        match &self.sims[0].trajectory {
            Some(tr) => tr.at(t).map(e::<S>),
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
) -> Truth {
    Truth::new(meas, plant, full_reference(q_d, &ex.0, &ex.1, alt))
}

/// The lanes' measurements `m[l]`, `l < S::LANES`, as one lane value.
#[inline(always)]
fn gather_measurement<S: Lane>(m: &[OutputMeasurement<f64>; MAX_LANES]) -> OutputMeasurement<S> {
    OutputMeasurement {
        q: Quat {
            w: gather(|l| e::<S>(m[l].q.w)),
            v: v3(|i| gather(|l| e::<S>(m[l].q.v[i]))),
        },
        z_m: gather(|l| e::<S>(m[l].z_m)),
    }
}

/// The lanes' plant states `f(l)`, `l < S::LANES`.
fn gather_plant<S: Lane>(f: impl Fn(usize) -> PlantState) -> PlantState<S> {
    let x0: Vec<PlantState> = (0..S::LANES).map(f).collect();
    PlantState {
        q: Quat {
            w: gather(|l| e::<S>(x0[l].q.w)),
            v: Vector3::from_fn(|i, _| gather(|l| e::<S>(x0[l].q.v[i]))),
        },
        omega_rad_s: Vector3::from_fn(|i, _| gather(|l| e::<S>(x0[l].omega_rad_s[i]))),
        z_m: gather(|l| e::<S>(x0[l].z_m)),
        zdot_m_s: gather(|l| e::<S>(x0[l].zdot_m_s)),
        xy_m: core::array::from_fn(|i| gather(|l| e::<S>(x0[l].xy_m[i]))),
        xy_dot_m_s: core::array::from_fn(|i| gather(|l| e::<S>(x0[l].xy_dot_m_s[i]))),
    }
}

/// The first measurement of a lane: one noise draw on its initial state (the
/// draw is returned too: in continuous mode it is step 0's).
fn first_measurement<S: Lane>(
    sn: &mut Sensors,
    pl: &PlantState<E<S>>,
) -> (OutputMeasurement<E<S>>, NoiseDraw) {
    let p64 = pl.map(to_f64);
    let noise = sn.draw();
    let m = sn.corrupt(&p64.q, p64.z_m, &noise);
    let m = OutputMeasurement {
        q: m.q.map(e::<S>),
        z_m: e::<S>(m.z_m),
    };
    (m, noise)
}

impl LaneView {
    /// A lane's view at t = 0, before its first tick.
    fn at_start(state: JointState, input: Truth) -> Self {
        LaneView {
            state,
            input,
            // Replaced at the first tick (k = 0), before anything is observed.
            diag: CommonDiag {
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
            },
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

impl<'a, S: Lane, L: BatchLaw<S>> Lockstep<'a, S, L> {
    /// The lanes at t = 0: initial plant states, initial controller states by each run's own
    /// law, and the views.
    fn start(b: &'a Batch<S>, law: &'a L) -> Self {
        let sims = &b.sims;
        let live = sims.len();
        let at = |l: usize| &sims[l.min(live - 1)];
        let x = gather_plant::<S>(|l| {
            let mut p = *at(l).initial();
            p.q = p.q.normalized().unwrap_or(p.q);
            p
        });
        let q_d64 = sims[0].attitude_ref.q_d0();
        let q_d = q_d64.map(e::<S>);
        let (rates0, alt0) = (
            sims[0].attitude_ref.rates(0.0),
            sims[0].altitude_ref.at(0.0),
        );
        let mut dead = [true; MAX_LANES];
        dead[..live].fill(false);
        let mut out = vec![None; live];
        let r0 = full_reference(&q_d.map(to_f64), &rates0.0, &rates0.1, &alt0).map(e::<S>);
        let flat0 = b.flat(0.0);
        let mut sensors: Vec<Sensors> = sims
            .iter()
            .map(|s| Sensors::new(&s.sensors, s.seed).with_oversampling(s.sensor_oversampling()))
            .collect();
        let mut init = [L::zeros(); MAX_LANES];
        let mut noise = vec![NoiseDraw::default(); live];
        for l in 0..S::LANES {
            let pl = x.lane(l);
            // The first measurement: one noise draw on the initial state.
            let meas = match sensors.get_mut(l) {
                Some(sn) => {
                    let (m, n) = first_measurement::<S>(sn, &pl);
                    noise[l] = n;
                    m
                }
                None => OutputMeasurement {
                    q: pl.q,
                    z_m: pl.z_m,
                },
            };
            let input = LaneInput {
                meas,
                plant: &pl,
                reference: &r0,
                flat: &flat0,
            };
            match law.initial_state(l, &input) {
                Ok(s) => init[l] = s,
                Err(err) if l < live => {
                    dead[l] = true;
                    out[l] = Some(RunOutcome::stopped(0, 0.0, err.into(), 0.0));
                }
                Err(_) => {}
            }
        }
        let xc = L::gather_state(&init);
        let views = (0..live)
            .map(|l| {
                let plant = x.lane(l).map(to_f64);
                LaneView::at_start(
                    JointState {
                        plant,
                        q_d: q_d64,
                        ctrl: L::any_state(&init[l]),
                        motors_n: [0.0; 4],
                    },
                    truth(exact(&plant), &plant, &q_d64, &rates0, &alt0),
                )
            })
            .collect();
        Self {
            b,
            law,
            h: sims[0].step.step_s,
            dead,
            out,
            x,
            q_d,
            xc: Box::new(xc),
            xd: Box::new(xc),
            xs: Box::new(xc),
            xn: Box::new(xc),
            views,
            details: None,
            fresh: [false; MAX_LANES],
            e0_prev: vec![None; live],
            held: Command {
                thrust_n: S::zero(),
                torque_nm: Vector3::zeros(),
            },
            steps_per_sample: sims
                .iter()
                .zip(&sensors)
                .map(|(s, sn)| match s.mode {
                    Mode::Sampled { steps_per_tick } => {
                        steps_per_tick / u64::from(sn.oversampling())
                    }
                    Mode::Continuous => 0,
                })
                .collect(),
            ideal_sensors: sims.iter().map(|s| s.sensors.is_ideal()).collect(),
            sensors,
            noise,
            motors: [S::zero(); 4],
            ideal_actuators: sims.iter().all(|s| s.actuators.is_ideal()),
            refs: ref_table(&sims[0], sims[0].step_count(), sims[0].step.step_s, &b.dist),
            counted: 0,
        }
    }

    /// The loop over `n` steps, in either mode: at each step the law (sampled: a controller
    /// tick every `steps_per_tick` steps, the command held in between; continuous: the law at
    /// the step's start, its `sgn` terms held), the observers, then RK4 over the step (sampled:
    /// the plant, `q_d` and the motors; continuous: the joint state, the law at every stage).
    #[inline(always)]
    fn steps<O: Observer>(&mut self, n: u64, mode: Mode, obs: &mut [O]) {
        let mut joint = matches!(mode, Mode::Continuous).then(|| self.joint());
        let mut ex0 = self.exo(0, false);
        for k in 0..=n {
            if self.dead.iter().all(|d| *d) {
                break;
            }
            let t = k as f64 * self.h;
            self.show_state();
            let hold = match (mode, &mut joint) {
                (Mode::Sampled { steps_per_tick }, _) => {
                    if k % steps_per_tick == 0 {
                        let keep = self.reads_details(k..k + steps_per_tick, obs);
                        self.tick(k, t, steps_per_tick as f64 * self.h, &ex0, keep);
                    } else {
                        self.oversample(k);
                    }
                    None
                }
                (Mode::Continuous, Some(j)) => {
                    let keep = self.reads_details(k..k + 1, obs);
                    Some(self.continuous_start(k, t, &ex0, j, keep))
                }
                (Mode::Continuous, None) => unreachable!("made above"),
            };
            self.observe(k, t, &ex0, obs, joint.as_ref().map(|j| &j.x.c));
            if k == n {
                break;
            }
            if (k + 1) % crate::progress::CHUNK == 0 {
                let lanes = self.b.sims.len() as u64;
                crate::progress::add(crate::progress::CHUNK * lanes);
                self.counted += crate::progress::CHUNK * lanes;
            }
            ex0 = match (&mut joint, hold) {
                (Some(j), Some(hold)) => self.continuous_advance(k, &ex0, &hold, j),
                _ => self.advance(k, &ex0),
            };
        }
    }

    /// Whether a live lane's observer reads the details at a step of `ks` (the steps until the
    /// next evaluation): if none does, the evaluation's details are not kept.
    #[inline(always)]
    fn reads_details<O: Observer>(&self, mut ks: core::ops::Range<u64>, obs: &[O]) -> bool {
        ks.any(|j| {
            obs.iter()
                .zip(&self.dead)
                .any(|(o, dead)| !dead && o.reads_details(j))
        })
    }

    /// The exogenous signals at step `k` (`half`: at `k·h + h/2`), from the table when there is
    /// one; the same values as [`Batch::exo`] at that instant.
    #[inline(always)]
    fn exo(&self, k: u64, half: bool) -> Exo<S> {
        let t = k as f64 * self.h;
        let t = if half { t + 0.5 * self.h } else { t };
        match &self.refs {
            Some(r) => {
                let a = if half { &r.half } else { &r.full }[k as usize];
                Exo {
                    rates: a.rates,
                    alt: a.alt,
                    dist: self.b.dist.at_known(t, Some((r.wave, a.sin))),
                }
            }
            None => self.b.exo(t),
        }
    }

    fn fail(&mut self, l: usize, t_s: f64, kind: SimErrorKind, steps: u64) {
        self.dead[l] = true;
        self.out[l] = Some(RunOutcome::stopped(steps, t_s, kind, 0.0));
    }

    /// The plant state and `q_d` each live lane's observer is shown (the joint state's plant part).
    #[inline(always)]
    fn show_state(&mut self) {
        let q_d = self.q_d.map(to_f64);
        for (l, v) in self.views.iter_mut().enumerate() {
            if !self.dead[l] {
                v.state.plant = self.x.lane(l).map(to_f64);
                v.state.q_d = q_d;
                v.state.motors_n = self.motors.map(|m| to_f64(lane(m, l)));
            }
        }
    }

    /// A controller tick at step `k` (time `t`) of period `tick_s`: every lane's command, held
    /// until the next tick, and its controller state advanced (`keep_details`: as for
    /// [`Lockstep::take`]).
    #[inline(always)]
    fn tick(&mut self, k: u64, t: f64, tick_s: f64, ex: &Exo<S>, keep_details: bool) {
        let q_d = self.q_d.map(to_f64);
        let r64 = full_reference(&q_d, &ex.rates.0, &ex.rates.1, &ex.alt);
        let r = r64.map(e::<S>);
        let meas = self.measure(t);
        let m = match &meas {
            Some(m) => gather_measurement::<S>(m),
            // Ideal sensors measure the lanes' plant itself.
            None => OutputMeasurement {
                q: self.x.q,
                z_m: self.x.z_m,
            },
        };
        let flat = self.b.flat(t);
        if k == 0 {
            self.first_state(t, &m, &r, &flat);
        }
        let law = self.law;
        let before = L::before(&self.xc);
        let (pre, ok) = law.prepare_at(k, &m, &self.x, &r, &flat);
        let h = S::splat(e::<S>(tick_s));
        let tick = tick_lanes_to(
            law.kernel(),
            &self.xc,
            &mut self.xd,
            &mut self.xs,
            &mut self.xn,
            &pre,
            ok,
            h,
            &self.dead,
        );
        core::mem::swap(&mut self.xc, &mut self.xn);
        let ev = Evaluation {
            error: &tick.error,
            plant: None,
            before: &before,
            diag: &tick.diag,
            hold: &tick.hold,
            command: &tick.command,
            r64: &r64,
        };
        self.take(k, t, &ev, meas, keep_details);
    }

    /// After the law's evaluation `ev` at step `k` (time `t`), for each live lane: its error
    /// stops it; else the runner guard on e0's sign (the law's declaration), then its view's
    /// held terms, command and rotor commands. The details (the input with the lanes'
    /// measurements `meas`, `None` for ideal sensors; the diagnostics) are kept for the
    /// views that read them ([`Lockstep::observe`]) when `keep_details` (an observer reads
    /// them before the next evaluation), else dropped. The command is held; at `k = 0` the
    /// motors start at the first commanded thrusts (the vehicle is armed at t = 0).
    #[inline(always)]
    fn take(
        &mut self,
        k: u64,
        t: f64,
        ev: &Evaluation<'_, S, L>,
        meas: Option<[OutputMeasurement<f64>; MAX_LANES]>,
        keep_details: bool,
    ) {
        for l in 0..self.views.len() {
            if self.dead[l] {
                continue;
            }
            if let Some(err) = ev.error[l] {
                self.fail(l, t, err.into(), k);
                continue;
            }
            let at = self.law.runner_guards(l).e0_sign_flip;
            if let Err(kind) = e0_flip_check(at, &mut self.e0_prev[l], L::e0(ev.diag, l)) {
                self.fail(l, t, kind, k);
                continue;
            }
            let command = ev.command.lane(l).map(to_f64);
            let v = &mut self.views[l];
            v.hold = L::hold_view(ev.hold, l);
            v.command = command;
            v.rotor_cmd = self.b.sims[l].actuators.command(&command);
            self.fresh[l] = false;
        }
        // Assigned only when kept (building `None` in place measured a copy of the whole struct).
        if keep_details {
            self.details = Some(Details {
                before: *ev.before,
                diag: *ev.diag,
                r64: *ev.r64,
                plant: *ev.plant.unwrap_or(&self.x),
                meas,
            });
        } else if self.details.is_some() {
            self.details = None;
        }
        self.held = *ev.command;
        if k == 0 {
            let live = self.views.len();
            let f = |l: usize, i: usize| e::<S>(self.views[l.min(live - 1)].rotor_cmd.0[i]);
            self.motors = core::array::from_fn(|i| gather(|l| f(l, i)));
        }
    }

    /// The controller state the first tick starts from: as `Sampled::step` does, each law's
    /// initial state from the first tick's input (with noisy sensors another draw than the one
    /// the run's start was checked with). A lane whose law rejects it stops at `t`.
    fn first_state(
        &mut self,
        t: f64,
        m: &OutputMeasurement<S>,
        r: &FullReference<E<S>>,
        flat: &FlatSample<E<S>>,
    ) {
        let live = self.views.len();
        let mut init = [L::zeros(); MAX_LANES];
        for (l, slot) in init.iter_mut().enumerate().take(S::LANES) {
            let plant = self.x.lane(l);
            let input = LaneInput {
                meas: OutputMeasurement {
                    q: m.q.map(|x| lane(x, l)),
                    z_m: lane(m.z_m, l),
                },
                plant: &plant,
                reference: r,
                flat,
            };
            match self.law.initial_state(l, &input) {
                Ok(x) => *slot = x,
                Err(err) if l < live && !self.dead[l] => self.fail(l, t, err.into(), 0),
                Err(_) => {}
            }
        }
        *self.xc = L::gather_state(&init);
    }

    /// Each lane's measurement at a tick at `t`: its own sensors' (noise, bias, quantisation,
    /// delay, oversampling mean), by `Sensors::at_tick`; the true state for
    /// ideal sensors and stopped lanes, the last run's for padding lanes. `None` when every
    /// run's sensors are ideal (the lanes' plant state is the measurement).
    #[inline(always)]
    fn measure(&mut self, t: f64) -> Option<[OutputMeasurement<f64>; MAX_LANES]> {
        if self.ideal_sensors.iter().all(|i| *i) {
            return None;
        }
        // The plant state of each live lane at this step is its view's (set by `show_state`);
        // padding lanes take the last run's.
        let live = self.views.len();
        let mut out = [exact(&self.views[live - 1].state.plant); MAX_LANES];
        for (m, v) in out.iter_mut().zip(&self.views) {
            *m = exact(&v.state.plant);
        }
        for (l, sn) in self.sensors.iter_mut().enumerate() {
            // Ideal sensors measure the true state (`Sensors::at_tick` returns it exactly).
            if !self.dead[l] && !self.ideal_sensors[l] {
                out[l] = sn.at_tick(t, &out[l].q, out[l].z_m);
            }
        }
        Some(out)
    }

    /// Between ticks: the oversampling sensors' samples at their instants (step `k`).
    #[inline(always)]
    fn oversample(&mut self, k: u64) {
        for (l, sn) in self.sensors.iter_mut().enumerate() {
            let n = self.steps_per_sample[l];
            if !self.dead[l] && sn.oversampling() > 1 && n > 0 && k.is_multiple_of(n) {
                let p = self.x.lane(l).map(to_f64);
                sn.oversample(&p.q, p.z_m);
            }
        }
    }

    /// Each live lane's observer sees step `k`, with the law's state `ctrl` (`None`: the last
    /// tick's) where it reads it ([`Observer::reads_law_state`]), and the details (the last
    /// evaluation's input and diagnostics, the step's disturbance) where it reads them
    /// ([`Observer::reads_details`]), extracted from the lanes once per evaluation.
    #[inline(always)]
    fn observe<O: Observer>(
        &mut self,
        k: u64,
        t: f64,
        ex: &Exo<S>,
        obs: &mut [O],
        ctrl: Option<&<L::K as LaneLaw<S>>::State>,
    ) {
        let ctrl = ctrl.unwrap_or(&self.xc);
        // The trajectory at this step, evaluated once for the views that read the details.
        let mut flat: Option<FlatSample<f64>> = None;
        for l in 0..self.views.len() {
            if self.dead[l] {
                continue;
            }
            let v = &mut self.views[l];
            if obs[l].reads_law_state(k) {
                L::write_state(ctrl, l, &mut v.state.ctrl);
            }
            if obs[l].reads_details(k) {
                if let Some(d) = self.details.as_ref().filter(|_| !self.fresh[l]) {
                    let plant = d.plant.lane(l).map(to_f64);
                    let meas = d.meas.map_or_else(|| exact(&plant), |m| m[l]);
                    v.input = Truth::new(meas, &plant, d.r64);
                    v.diag = L::diag_view(&d.before, &d.diag, l);
                    self.fresh[l] = true;
                }
                let f = |x: S| to_f64(lane(x, l));
                v.dist = DisturbanceValue {
                    torque_nm: ex.dist.0.map(f),
                    force_z_n: f(ex.dist.1),
                };
            }
            let reads = obs[l].reads_details(k);
            let position_ref = match &self.b.sims[0].trajectory {
                Some(tr) if reads => Some(&*flat.get_or_insert_with(|| tr.at(t))),
                _ => None,
            };
            let command = v.command;
            let (rotor_cmd_n, saturated) = v.rotor_cmd;
            if k == 0 {
                v.state.motors_n = rotor_cmd_n;
            }
            obs[l].on_step(&StepView {
                k,
                t_s: t,
                state: &v.state,
                input: &v.input,
                hold: &v.hold,
                command: &command,
                diag: &v.diag,
                rotor_n: match self.b.sims[l].actuators.time_constant_s > 0.0 {
                    true => v.state.motors_n,
                    false => rotor_cmd_n,
                },
                rotor_cmd_n,
                saturated,
                disturbance: &v.dist,
                altitude_ref: &ex.alt,
                omega_d_rad_s: &ex.rates.0,
                position_ref,
            });
        }
    }

    /// RK4 over `[t, t + h]`: the plant per lane, `q_d` shared, the command held; then the
    /// runner guards in their order (finite, divergence, norm drift of q and q_d) and the
    /// renormalisation. Returns the exogenous signals at `t + h`.
    #[inline(always)]
    fn advance(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        let h = self.h;
        let (ex_half, ex1) = (self.exo(k, true), self.exo(k + 1, false));
        let (p, held) = (&self.b.plant, self.held);
        let w_d = |ex: &Exo<S>| ex.rates.0.map(e::<S>);
        let (w0, w_half, w1) = (w_d(ex0), w_d(&ex_half), w_d(&ex1));
        let w = World {
            plant: self.x,
            q_d: self.q_d,
            motors: self.motors,
        };
        let this = &*self;
        // `world_rate` with ω_d mapped once per instant, not per stage (this is the hot loop
        // of a sampled campaign: calling `world_rate` here measured 10 % slower).
        let rate = world_stage(
            #[inline(always)]
            |s: Stage, ws: &World<S>, d: &mut World<S>| {
                let (ex, w_d) = match s {
                    Stage::Start => (ex0, &w0),
                    Stage::Mid => (&ex_half, &w_half),
                    Stage::End => (&ex1, &w1),
                };
                let (wrench, motors) = match this.ideal_actuators {
                    true => (held, [S::zero(); 4]),
                    false => this.actuated(&held, &ws.motors, |j, _| this.views[j].rotor_cmd.0),
                };
                d.plant = p.derivative(&ws.plant, &wrench, &ex.dist.0, ex.dist.1);
                d.q_d = ws.q_d.kinematics(w_d);
                d.motors = motors;
                Ok::<_, Infallible>(())
            },
        );
        let (mut d, mut xs, mut wn) = (w, w, w);
        let Ok(()) = rate(Stage::Start, &w, &mut d);
        let Ok(()) = rk4_step_in_place(&w, S::splat(e::<S>(h)), &mut d, &mut xs, &mut wn, rate);
        self.settle(k, &mut wn);
        (self.x, self.q_d, self.motors) = (wn.plant, wn.q_d, wn.motors);
        ex1
    }

    /// The derivative of the world at one stage: the plant under the wrench of the lanes'
    /// commands `cmd` (through each run's actuators; `f_cmd` as for [`Lockstep::actuated`]),
    /// `q_d` by (7).
    #[inline(always)]
    fn world_rate(
        &self,
        w: &World<S>,
        ex: &Exo<S>,
        cmd: &Command<S>,
        f_cmd: impl Fn(usize, usize) -> [f64; 4],
    ) -> World<S> {
        let (wrench, motors) = match self.ideal_actuators {
            true => (*cmd, [S::zero(); 4]),
            false => self.actuated(cmd, &w.motors, f_cmd),
        };
        World {
            plant: self
                .b
                .plant
                .derivative(&w.plant, &wrench, &ex.dist.0, ex.dist.1),
            q_d: w.q_d.kinematics(&ex.rates.0.map(e::<S>)),
            motors,
        }
    }

    /// After step `k`: the runner guards on the world `w` it reached ([`Lockstep::check`]),
    /// then `q` and `q_d` renormalised.
    #[inline(always)]
    fn settle(&mut self, k: u64, w: &mut World<S>) {
        self.check(k, &w.plant, &w.q_d);
        let nrm = w.plant.q.norm();
        w.plant.q = w.plant.q.scale(S::one() / nrm);
        let nrm_d = w.q_d.norm();
        w.q_d = w.q_d.scale(c::<E<S>>(1.0) / nrm_d);
    }

    /// The wrench the plant gets and the motors' rate, per lane, for actuators that are not
    /// all ideal (the law's wrench for ideal actuators; the mixer (94) of the limited rotor
    /// commands; with motor lag, of the motors' thrusts, which move by `ḟ = (f_cmd − f)/τ_m`).
    /// `f_cmd(j, l)`: the commanded rotor thrusts of lane `l`, whose run (a padding lane's: the
    /// last one) is `j`.
    #[inline(always)]
    fn actuated(
        &self,
        held: &Command<S>,
        motors: &[S; 4],
        f_cmd: impl Fn(usize, usize) -> [f64; 4],
    ) -> (Command<S>, [S; 4]) {
        let live = self.views.len();
        let mut per_lane: [Actuated; MAX_LANES] = [(Command::zero(), [0.0; 4]); MAX_LANES];
        // The lanes of `S` only (not all `MAX_LANES`: a mixer per lane is most of this).
        for (l, out) in per_lane.iter_mut().enumerate().take(S::LANES) {
            let j = l.min(live - 1);
            let sim = &self.b.sims[j];
            let f_cmd = &f_cmd(j, l);
            let a = &sim.actuators;
            let m: [f64; 4] = core::array::from_fn(|i| to_f64(lane(motors[i], l)));
            *out = if a.is_ideal() {
                (held.lane(l).map(to_f64), [0.0; 4])
            } else if a.time_constant_s > 0.0 {
                (sim.mixer.wrench(&m), a.rate(&m, f_cmd))
            } else {
                (sim.mixer.wrench(f_cmd), [0.0; 4])
            };
        }
        let g = |f: &dyn Fn(&Actuated) -> f64| gather::<S>(|l| e::<S>(f(&per_lane[l])));
        (
            Command {
                thrust_n: g(&|w| w.0.thrust_n),
                torque_nm: v3(|i| g(&|w| w.0.torque_nm[i])),
            },
            core::array::from_fn(|i| g(&|w| w.1[i])),
        )
    }

    /// The runner guards after step `k`, per live lane.
    #[inline(always)]
    fn check(&mut self, k: u64, xn: &PlantState<S>, qdn: &Quat<E<S>>) {
        let t_next = (k + 1) as f64 * self.h;
        let finite_l = finite(xn.finiteness_sum());
        let qd_finite = qdn.to_array().iter().all(|v| v.is_finite());
        let inside = inside_bounds(xn);
        let nrm = xn.q.norm();
        let tol = self.b.sims[0].step.norm_drift_tol;
        let drift_d = to_f64((qdn.norm() - c::<E<S>>(1.0)).abs());
        let quick = all(finite_l & inside) && qd_finite && drift_d <= tol;
        for l in 0..self.views.len() {
            if self.dead[l] {
                continue;
            }
            let drift = to_f64((lane(nrm, l) - c::<E<S>>(1.0)).abs());
            if quick && drift <= tol {
                continue;
            }
            let pl = xn.lane(l).map(to_f64);
            let kind = if !(mask_lane(finite_l, l) || pl.is_finite()) || !qd_finite {
                Some(SimErrorKind::NonFiniteState)
            } else if let Some(kind) = divergence(&pl).filter(|_| !mask_lane(inside, l)) {
                Some(kind)
            } else if drift > tol {
                Some(SimErrorKind::NormDrift {
                    which: Which::Q,
                    drift,
                    tol,
                })
            } else if drift_d > tol {
                Some(SimErrorKind::NormDrift {
                    which: Which::Qd,
                    drift: drift_d,
                    tol,
                })
            } else {
                None
            };
            if let Some(kind) = kind {
                self.fail(l, t_next, kind, k + 1);
            }
        }
    }
}
