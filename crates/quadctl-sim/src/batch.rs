//! The lock-step campaign engine: `L` runs of the sampled-data paper loop advanced together, one
//! run per SIMD lane ([`quadctl_core::batch`]). Lane `l` computes bit for bit what
//! [`Simulation::run`] computes for run `l` — same operations in the same order, the observers
//! see the same [`StepView`]s and the same guard stops the run at the same step — so a campaign
//! gives identical outputs with either engine (tested); the batch is only faster.
//!
//! What the lanes share: the references (so `q_d`, `ω_d`, `z_d` and the NN hidden layer are
//! computed once per batch), the step, the horizon, the tick and the kinds of switching element.
//! What is per lane: plant parameters, initial state, disturbances, gains and guards. Runs that
//! do not fit (continuous mode, another law, sensor or actuator models) stay on the scalar
//! runner; [`batchable`] says why.

// Lane loops index several arrays in lock step; an index is clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use std::convert::Infallible;
use std::time::Instant;

use nalgebra::Vector3;
use quadctl_core::batch::{Lanes, Mask, MeasL, OfbBatch, OfbStateL, QuatL, V3};
use quadctl_core::ode::{OdeState, Stage, rk4_step};
use quadctl_core::ofb::{OfbState, OutputMeasurement, Xian2015Ofb};
use quadctl_core::{Command, Quat};

use crate::disturbance::Signal;
use crate::error::{SimErrorKind, Which};
use crate::law::{AnyLaw, AnyState, CommonDiag, Truth};
use crate::plant::{DampingSign, DisturbanceValue, PlantModel, PlantState};
use crate::reference::{AltitudeReference, AltitudeSample, AttitudeReference, full_reference};
use crate::runner::{
    JointState, Mode, Observer, RunOutcome, Simulation, StartView, StepView, divergence,
};

/// Lanes per batch: four `f64` fill one AVX register (two SSE2 registers).
pub const LANES: usize = 4;

/// Why a set of runs cannot share a batch (the first reason found).
pub fn batchable(sims: &[Simulation]) -> Result<(), &'static str> {
    let Some(s0) = sims.first() else {
        return Err("no runs");
    };
    for s in sims {
        if !matches!(s.mode, Mode::Sampled { .. }) {
            return Err("controller.mode is not \"sampled\"");
        }
        if !matches!(s.controller, AnyLaw::Xian2015Ofb(_)) {
            return Err("controller.kind is not \"xian2015-ofb\"");
        }
        if !s.actuators.is_ideal() {
            return Err("actuators are not ideal");
        }
        if !s.sensors.is_ideal() {
            return Err("sensors are not ideal");
        }
        if s.mode != s0.mode || s.step != s0.step {
            return Err("runs differ in sim.step_s, sim.t_final_s or controller.rate_hz");
        }
        if s.attitude_ref != s0.attitude_ref || s.altitude_ref != s0.altitude_ref {
            return Err("runs differ in the reference");
        }
        if s.plant.params.model != s0.plant.params.model {
            return Err("runs differ in plant.model");
        }
    }
    let law0 = ofb(s0).expect("checked above");
    for s in sims {
        quadctl_core::batch::compatible(&law0, &ofb(s).expect("checked above"))
            .map_err(|e| e.field())?;
    }
    Ok(())
}

fn ofb(s: &Simulation) -> Option<Xian2015Ofb<f64>> {
    match s.controller {
        AnyLaw::Xian2015Ofb(c) => Some(c),
        _ => None,
    }
}

/// The plant of (1) per lane ([`PlantState`]).
#[derive(Clone, Copy)]
struct PlantL<const L: usize> {
    q: QuatL<L>,
    omega: V3<L>,
    z: Lanes<L>,
    zdot: Lanes<L>,
    xy: [Lanes<L>; 2],
    xy_dot: [Lanes<L>; 2],
}

impl<const L: usize> OdeState<f64> for PlantL<L> {
    #[inline(always)]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            q: self.q.add_scaled(k, &d.q),
            omega: self.omega.add_scaled(k, &d.omega),
            z: self.z + k * d.z,
            zdot: self.zdot + k * d.zdot,
            xy: [self.xy[0] + k * d.xy[0], self.xy[1] + k * d.xy[1]],
            xy_dot: [
                self.xy_dot[0] + k * d.xy_dot[0],
                self.xy_dot[1] + k * d.xy_dot[1],
            ],
        }
    }
}

impl<const L: usize> PlantL<L> {
    fn lane(&self, l: usize) -> PlantState {
        PlantState {
            q: self.q.lane(l),
            omega_rad_s: Vector3::from(self.omega.lane(l)),
            z_m: self.z.0[l],
            zdot_m_s: self.zdot.0[l],
            xy_m: [self.xy[0].0[l], self.xy[1].0[l]],
            xy_dot_m_s: [self.xy_dot[0].0[l], self.xy_dot[1].0[l]],
        }
    }

    /// Whether lane `l` (finite) is inside the bounds of [`divergence`], read from the lane
    /// arrays: the per-step check builds no `PlantState` unless a bound is crossed.
    #[inline(always)]
    fn inside_bounds(&self, l: usize) -> bool {
        use crate::runner::{DIVERGENCE_OMEGA_RAD_S, DIVERGENCE_POSITION_M, DIVERGENCE_SPEED_M_S};
        let a = |x: &Lanes<L>| x.0[l].abs();
        let pos = a(&self.z).max(a(&self.xy[0])).max(a(&self.xy[1]));
        let vel = a(&self.zdot)
            .max(a(&self.xy_dot[0]))
            .max(a(&self.xy_dot[1]));
        let w = a(&self.omega.x).max(a(&self.omega.y)).max(a(&self.omega.z));
        pos <= DIVERGENCE_POSITION_M && vel <= DIVERGENCE_SPEED_M_S && w <= DIVERGENCE_OMEGA_RAD_S
    }

    /// [`PlantState::is_finite`] per lane: a sum of the components is finite only if every
    /// component is, so the test itself runs only when a lane's sum is not.
    #[inline(always)]
    fn finite(&self) -> Mask<L> {
        let sum = self.q.w
            + self.q.v.sum()
            + self.omega.sum()
            + self.z
            + self.zdot
            + self.xy[0]
            + self.xy[1]
            + self.xy_dot[0]
            + self.xy_dot[1];
        let mut ok = sum.finite();
        if ok.iter().all(|f| *f) {
            return ok;
        }
        for (l, ok) in ok.iter_mut().enumerate() {
            *ok = self.lane(l).is_finite();
        }
        ok
    }
}

/// What the lock-step plant step integrates: the plant per lane and the shared `q_d` of (7).
#[derive(Clone, Copy)]
struct WorldL<const L: usize> {
    plant: PlantL<L>,
    q_d: Quat<f64>,
}

impl<const L: usize> OdeState<f64> for WorldL<L> {
    #[inline(always)]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            plant: self.plant.add_scaled(k, &d.plant),
            q_d: self.q_d.add_scaled(k, &d.q_d),
        }
    }
}

/// Plant parameters per lane ([`crate::plant::PlantParams`]).
#[derive(Clone, Copy)]
struct PlantParamsL<const L: usize> {
    mass: Lanes<L>,
    inertia: V3<L>,
    kz: Lanes<L>,
    gravity: Lanes<L>,
    damping_g: [Lanes<L>; 6],
    /// +1 for the paper's `+N(ω)`, −1 for the dissipative sign (an exact sign flip).
    damping_sign: Lanes<L>,
    six_dof: bool,
}

/// The command held over a tick, per lane.
#[derive(Clone, Copy)]
struct CommandL<const L: usize> {
    thrust: Lanes<L>,
    torque: V3<L>,
}

impl<const L: usize> PlantParamsL<L> {
    /// [`crate::plant::Plant::derivative`] per lane, same operations in the same order.
    #[inline(always)]
    fn derivative(
        &self,
        x: &PlantL<L>,
        cmd: &CommandL<L>,
        d_tau: &V3<L>,
        d_f: Lanes<L>,
    ) -> PlantL<L> {
        let w = &x.omega;
        let jw = self.inertia.component_mul(*w);
        let g = &self.damping_g;
        let n = V3 {
            x: (g[0] + g[1] * w.x.abs()) * w.x,
            y: (g[2] + g[3] * w.y.abs()) * w.y,
            z: (g[4] + g[5] * w.z.abs()) * w.z,
        }
        .scale(self.damping_sign);
        let moment = jw.cross(w) + n + cmd.torque + *d_tau; // S(Jω)ω = (Jω) × ω
        let zddot =
            (-self.kz * x.zdot - self.mass * self.gravity + x.q.tilt_factor() * cmd.thrust + d_f)
                / self.mass;
        let (xy, xy_dot) = if self.six_dof {
            let q = &x.q;
            let b3 = [
                2.0 * (q.v.x * q.v.z + q.w * q.v.y),
                2.0 * (q.v.y * q.v.z - q.w * q.v.x),
            ];
            let acc = |i: usize| (b3[i] * cmd.thrust - self.kz * x.xy_dot[i]) / self.mass;
            (x.xy_dot, [acc(0), acc(1)])
        } else {
            ([Lanes::zero(); 2], [Lanes::zero(); 2])
        };
        PlantL {
            q: x.q.kinematics(w),
            omega: moment.component_div(self.inertia),
            z: x.zdot,
            zdot: zddot,
            xy,
            xy_dot,
        }
    }
}

/// The disturbances of (92) for all lanes. When every lane's channel is a sinusoid of one
/// frequency and phase (amplitudes and offsets may differ) or zero, the sine is computed once per
/// channel for the batch and each lane takes `offset + amplitude·sin`, the scalar
/// [`crate::disturbance::Disturbances::at`]'s operations; otherwise each lane evaluates its own.
#[derive(Clone, Copy)]
enum DistL<const L: usize> {
    Shared {
        /// `(ω, φ)` per channel (torque 1–3, force), `None` when zero in every lane.
        wave: [Option<(f64, f64)>; 4],
        amplitude: [Lanes<L>; 4],
        offset: [Lanes<L>; 4],
    },
    PerLane,
}

impl<const L: usize> DistL<L> {
    fn new(sims: &[Simulation; L]) -> Self {
        let mut wave = [None; 4];
        let mut amplitude = [Lanes::zero(); 4];
        let mut offset = [Lanes::zero(); 4];
        for c in 0..4 {
            for (l, s) in sims.iter().enumerate() {
                if let Signal::Sinusoid {
                    amplitude: a,
                    freq_rad_s,
                    phase_rad,
                    offset: o,
                } = *s.disturbances.channels()[c]
                {
                    match wave[c] {
                        None => wave[c] = Some((freq_rad_s, phase_rad)),
                        Some(w) if w == (freq_rad_s, phase_rad) => {}
                        Some(_) => return DistL::PerLane,
                    }
                    amplitude[c].0[l] = a;
                    offset[c].0[l] = o;
                }
            }
        }
        DistL::Shared {
            wave,
            amplitude,
            offset,
        }
    }

    #[inline(always)]
    fn at(&self, sims: &[Simulation; L], t: f64) -> (V3<L>, Lanes<L>) {
        match self {
            DistL::Shared {
                wave,
                amplitude,
                offset,
            } => {
                let mut memo: Option<((f64, f64), f64)> = None;
                let mut v = [Lanes::zero(); 4];
                for c in 0..4 {
                    if let Some((f, p)) = wave[c] {
                        let sn = match memo {
                            Some((w, sn)) if w == (f, p) => sn,
                            _ => {
                                let sn = (f * t + p).sin();
                                memo = Some(((f, p), sn));
                                sn
                            }
                        };
                        // A lane whose channel is zero has amplitude and offset 0: 0 + 0·sin = +0.
                        v[c] = offset[c] + amplitude[c] * sn;
                    }
                }
                (
                    V3 {
                        x: v[0],
                        y: v[1],
                        z: v[2],
                    },
                    v[3],
                )
            }
            DistL::PerLane => {
                let d: [DisturbanceValue; L] = core::array::from_fn(|l| sims[l].disturbances.at(t));
                (
                    V3::from_fn(|l| d[l].torque_nm.into()),
                    Lanes::from_fn(|l| d[l].force_z_n),
                )
            }
        }
    }
}

/// What one lane's observer is shown: the scalar runner's joint state and the input, diagnostics,
/// held signs, command and commanded rotor thrusts of the last tick.
struct LaneView {
    state: JointState,
    input: Truth,
    diag: CommonDiag,
    hold: [f64; 4],
    command: Command<f64>,
    rotor_cmd: ([f64; 4], bool),
}

/// `L` batchable runs (see [`batchable`]); fewer live runs are padded with copies of the first.
pub struct Batch<const L: usize> {
    sims: [Simulation; L],
    live: usize,
    ofb: OfbBatch<L>,
    plant: PlantParamsL<L>,
    dist: DistL<L>,
}

impl<const L: usize> Batch<L> {
    /// Gathers up to `L` runs; `None` with the reason when they cannot share a batch.
    pub fn new(runs: &[Simulation]) -> Result<Self, &'static str> {
        if runs.is_empty() || runs.len() > L {
            return Err("a batch takes from one run up to its lane count");
        }
        batchable(runs)?;
        let sims: [Simulation; L] = core::array::from_fn(|l| runs[l.min(runs.len() - 1)]);
        let laws: [Xian2015Ofb<f64>; L] =
            core::array::from_fn(|l| ofb(&sims[l]).expect("checked by batchable"));
        let ofb = OfbBatch::new(&laws).map_err(|e| e.field())?;
        let pp = |f: &dyn Fn(&crate::plant::PlantParams) -> f64| {
            Lanes::from_fn(|l| f(&sims[l].plant.params))
        };
        let plant = PlantParamsL {
            mass: pp(&|p| p.mass_kg),
            inertia: V3::from_fn(|l| sims[l].plant.params.inertia_kg_m2.into()),
            kz: pp(&|p| p.kz_n_s_per_m),
            gravity: pp(&|p| p.gravity_m_s2),
            damping_g: core::array::from_fn(|i| pp(&|p| p.damping_g[i])),
            damping_sign: pp(&|p| match p.damping_sign {
                DampingSign::Paper => 1.0,
                DampingSign::Dissipative => -1.0,
            }),
            six_dof: sims[0].plant.params.model == PlantModel::SixDof,
        };
        Ok(Self {
            dist: DistL::new(&sims),
            sims,
            live: runs.len(),
            ofb,
            plant,
        })
    }

    /// Runs every live lane to `t_final_s` or to its first guard, with one observer per live
    /// lane (`obs.len()` must equal the number of runs given to [`Batch::new`]). Uses AVX2 where
    /// the CPU has it (detected at run time; the results are the same bits either way, since
    /// no operation is fused or reordered).
    pub fn run<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked on the line above.
            return unsafe { self.run_avx2(obs) };
        }
        self.run_portable(obs)
    }

    /// [`Batch::run`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn run_avx2<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        self.run_impl(obs)
    }

    /// [`Batch::run`] for the target's baseline instruction set (SSE2 on x86-64), whatever the
    /// CPU supports; tested to give the same bits as the AVX2 path.
    pub fn run_portable<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        self.run_impl(obs)
    }

    #[inline(always)]
    fn run_impl<O: Observer>(&self, obs: &mut [O]) -> Vec<RunOutcome> {
        assert_eq!(obs.len(), self.live, "one observer per run");
        let start = Instant::now();
        let s0 = &self.sims[0];
        let h = s0.step.step_s;
        let n = s0.step_count();
        for (o, sim) in obs.iter_mut().zip(&self.sims) {
            o.on_start(&StartView { sim, steps: n });
        }
        let Mode::Sampled { steps_per_tick } = s0.mode else {
            unreachable!("checked by batchable")
        };
        let tick_s = steps_per_tick as f64 * h;
        let mut out: Vec<Option<RunOutcome>> = vec![None; self.live];
        // Padding lanes are dead from the start.
        let mut dead: Mask<L> = core::array::from_fn(|l| l >= self.live);
        let fail = |out: &mut Vec<Option<RunOutcome>>,
                    dead: &mut Mask<L>,
                    l: usize,
                    t_s: f64,
                    kind: SimErrorKind,
                    steps: u64| {
            dead[l] = true;
            out[l] = Some(RunOutcome::stopped(steps, t_s, kind, 0.0));
        };

        let mut x = PlantL {
            q: QuatL::from_fn(|l| {
                let q = self.sims[l].initial.q;
                q.normalized().unwrap_or(q)
            }),
            omega: V3::from_fn(|l| self.sims[l].initial.omega_rad_s.into()),
            z: Lanes::from_fn(|l| self.sims[l].initial.z_m),
            zdot: Lanes::from_fn(|l| self.sims[l].initial.zdot_m_s),
            xy: core::array::from_fn(|i| Lanes::from_fn(|l| self.sims[l].initial.xy_m[i])),
            xy_dot: core::array::from_fn(|i| {
                Lanes::from_fn(|l| self.sims[l].initial.xy_dot_m_s[i])
            }),
        };
        let mut q_d = s0.attitude_ref.q_d0();
        let exo = |t: f64| (s0.attitude_ref.rates(t), s0.altitude_ref.at(t));
        let (mut rates0, mut alt0) = exo(0.0);
        let mut dist0 = self.dist.at(&self.sims, 0.0);

        // What lane `l` knows at an instant (ideal sensors: the measurement is the true q, z).
        let truth = |plant: &PlantState,
                     q_d: &Quat<f64>,
                     rates: &(Vector3<f64>, Vector3<f64>),
                     alt: &AltitudeSample| {
            let meas = OutputMeasurement {
                q: plant.q,
                z_m: plant.z_m,
            };
            Truth::new(meas, plant, full_reference(q_d, &rates.0, &rates.1, alt))
        };
        // Initial controller states, by each run's own law (as the scalar runner does).
        let mut init = [OfbState::<f64>::zeros(); L];
        for l in 0..L {
            use quadctl_core::Controller;
            match self.sims[l]
                .controller
                .initial_state(&truth(&x.lane(l), &q_d, &rates0, &alt0))
            {
                Ok(AnyState::Ofb(s)) => init[l] = s,
                Ok(_) => unreachable!("an ofb law has an ofb state"),
                Err(e) if l < self.live => fail(&mut out, &mut dead, l, 0.0, e.into(), 0),
                Err(_) => {}
            }
        }
        let mut xc = OfbStateL::from_lanes(&init);

        // What each lane's observer is shown (the scalar runner's `x` and `held`).
        let mut views: Vec<LaneView> = (0..self.live)
            .map(|l| LaneView {
                state: JointState {
                    plant: x.lane(l),
                    q_d,
                    ctrl: AnyState::Ofb(init[l]),
                    motors_n: [0.0; 4],
                },
                input: truth(&x.lane(l), &q_d, &rates0, &alt0),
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
                },
                hold: [0.0; 4],
                command: Command::zero(),
                rotor_cmd: ([0.0; 4], false),
            })
            .collect();
        let mut e0_prev: Vec<Option<f64>> = vec![None; self.live];
        // As in the scalar runner, the e0 sign-flip guard is the law's declaration.
        let e0_flip: Vec<_> = (0..self.live)
            .map(|l| {
                use quadctl_core::Controller;
                self.sims[l].controller.runner_guards().e0_sign_flip
            })
            .collect();
        let mut held = CommandL {
            thrust: Lanes::zero(),
            torque: V3::zero(),
        };
        for k in 0..=n {
            if dead.iter().all(|d| *d) {
                break;
            }
            let t = k as f64 * h;
            for l in 0..self.live {
                if !dead[l] {
                    views[l].state.plant = x.lane(l);
                    views[l].state.q_d = q_d;
                }
            }
            if k % steps_per_tick == 0 {
                let r = full_reference(&q_d, &rates0.0, &rates0.1, &alt0).tracking();
                let m = MeasL { q: x.q, z_m: x.z };
                let (e_f, e_fz) = (xc.e_f, xc.e_fz);
                let tick = self.ofb.tick(&mut xc, &m, &r, tick_s, &dead);
                for l in 0..self.live {
                    if dead[l] {
                        continue;
                    }
                    if let Some(e) = tick.error[l] {
                        fail(&mut out, &mut dead, l, t, e.into(), k);
                        continue;
                    }
                    let (command, diag, hold) = tick.lane(l);
                    // The scalar runner checks e0 at every step; between ticks it is held, so
                    // only a tick can flip its sign.
                    if let Some(at) = e0_flip[l] {
                        let e0 = diag.e_q.w;
                        if let Some(prev) = e0_prev[l]
                            && prev * e0 < 0.0
                        {
                            let kind = SimErrorKind::E0SignFlip {
                                before: prev,
                                after: e0,
                                at,
                            };
                            fail(&mut out, &mut dead, l, t, kind, k);
                            continue;
                        }
                        e0_prev[l] = Some(e0);
                    }
                    let v = &mut views[l];
                    v.input = truth(&v.state.plant, &q_d, &rates0, &alt0);
                    if let AnyState::Ofb(s) = &mut v.state.ctrl {
                        xc.write_lane(l, s);
                    }
                    v.diag = CommonDiag::ofb(&diag, Vector3::from(e_f.lane(l)), e_fz.0[l]);
                    v.hold = [
                        hold.attitude.x,
                        hold.attitude.y,
                        hold.attitude.z,
                        hold.altitude,
                    ];
                    v.command = command;
                    v.rotor_cmd = self.sims[l].actuators.command(&command);
                }
                held = CommandL {
                    thrust: tick.thrust_n,
                    torque: tick.torque_nm,
                };
            }
            for l in 0..self.live {
                if dead[l] {
                    continue;
                }
                let v = &mut views[l];
                let command = v.command;
                let (rotor_cmd_n, saturated) = v.rotor_cmd;
                if k == 0 {
                    v.state.motors_n = rotor_cmd_n;
                }
                let dist = DisturbanceValue {
                    torque_nm: Vector3::from(dist0.0.lane(l)),
                    force_z_n: dist0.1.0[l],
                };
                obs[l].on_step(&StepView {
                    k,
                    t_s: t,
                    state: &v.state,
                    input: &v.input,
                    hold: &v.hold,
                    command: &command,
                    diag: &v.diag,
                    rotor_n: rotor_cmd_n,
                    rotor_cmd_n,
                    saturated,
                    disturbance: &dist,
                    altitude_ref: &alt0,
                    omega_d_rad_s: &rates0.0,
                });
            }
            if k == n {
                break;
            }

            // ---- RK4 over [t, t + h]: plant per lane, q_d shared, command held ----
            let t_next = (k + 1) as f64 * h;
            let (ex_half, ex1) = (exo(t + 0.5 * h), exo(t_next));
            let (d_half, d1) = (
                self.dist.at(&self.sims, t + 0.5 * h),
                self.dist.at(&self.sims, t_next),
            );
            let p = &self.plant;
            let w = WorldL { plant: x, q_d };
            let Ok(WorldL {
                plant: mut xn,
                q_d: mut qdn,
            }) = rk4_step(
                &w,
                h,
                None,
                #[inline(always)]
                |s, ws| {
                    let ((d_tau, d_f), w_d) = match s {
                        Stage::Start => (&dist0, &rates0.0),
                        Stage::Mid => (&d_half, &ex_half.0.0),
                        Stage::End => (&d1, &ex1.0.0),
                    };
                    Ok::<_, Infallible>(WorldL {
                        plant: p.derivative(&ws.plant, &held, d_tau, *d_f),
                        q_d: ws.q_d.kinematics(w_d),
                    })
                },
            );
            let finite = xn.finite();
            let qd_finite = qdn.to_array().iter().all(|v| v.is_finite());
            let nrm = xn.q.norm();
            let nrm_d = qdn.norm();
            let tol = s0.step.norm_drift_tol;
            let drift_d = (nrm_d - 1.0).abs();
            for l in 0..self.live {
                if dead[l] {
                    continue;
                }
                if !finite[l] || !qd_finite {
                    fail(
                        &mut out,
                        &mut dead,
                        l,
                        t_next,
                        SimErrorKind::NonFiniteState,
                        k + 1,
                    );
                    continue;
                }
                if !xn.inside_bounds(l)
                    && let Some(kind) = divergence(&xn.lane(l))
                {
                    fail(&mut out, &mut dead, l, t_next, kind, k + 1);
                    continue;
                }
                let drift = (nrm.0[l] - 1.0).abs();
                if drift > tol {
                    let kind = SimErrorKind::NormDrift {
                        which: Which::Q,
                        drift,
                        tol,
                    };
                    fail(&mut out, &mut dead, l, t_next, kind, k + 1);
                } else if drift_d > tol {
                    let kind = SimErrorKind::NormDrift {
                        which: Which::Qd,
                        drift: drift_d,
                        tol,
                    };
                    fail(&mut out, &mut dead, l, t_next, kind, k + 1);
                }
            }
            xn.q = xn.q.scale(1.0 / nrm);
            qdn = qdn.scale(1.0 / nrm_d);
            x = xn;
            q_d = qdn;
            (rates0, alt0) = ex1;
            dist0 = d1;
        }
        let per_run = start.elapsed().as_secs_f64() / self.live as f64;
        let outs: Vec<RunOutcome> = out
            .into_iter()
            .map(|o| match o {
                Some(mut o) => {
                    o.integrate_seconds = per_run;
                    o
                }
                None => RunOutcome::completed(n, h, per_run),
            })
            .collect();
        for (o, outcome) in obs.iter_mut().zip(&outs) {
            o.on_finish(outcome);
        }
        outs
    }
}
