//! The closed-loop runner: fixed-step classical RK4 on the joint state (plant, `q_d`, controller,
//! motors), exactly as the errata file prescribes for the continuous-time loop:
//!
//! * `sgn(·)` terms are evaluated once at the start of each step and held over its four stages
//!   (a `1/h` Hz switching element); every other term is evaluated at each stage;
//! * `q` and `q_d` are renormalised after each step;
//! * the command logged at a step is the stage-1 command, the one that was integrated.
//!
//! In sampled-data mode ([`Mode::Sampled`]) the controller instead runs as a discrete-time
//! system (`quadctl_core::Sampled`): every `steps_per_tick` plant steps it reads the (sampled,
//! possibly delayed and noisy) measurement, emits a command that is held (ZOH) and advances its
//! own states over the period by one RK4 step with that measurement held; the plant, `q_d` and
//! the motors are integrated by RK4 at the plant step in between.
//!
//! The runner owns cadence and stop reasons; what is kept of a run is decided by an
//! [`Observer`] (argmin's Executor/Observer split). A guard that trips stops the run with a
//! [`SimError`] while everything observed up to that point is kept.

use std::convert::Infallible;
use std::time::Instant;

use nalgebra::Vector3;
use quadctl_core::controller::Controller;
use quadctl_core::ode::{OdeState, Stage, rk4_step, rk4_step_in_place};
use quadctl_core::ofb::OutputMeasurement;

use crate::law::{AnyHold, AnyLaw, AnyState, CommonDiag, Truth};
use quadctl_core::{Command, QuadMixer, Quat, Sampled};

use crate::actuators::Actuators;
use crate::disturbance::Disturbances;
use crate::error::{Quantity, SimError, SimErrorKind, Which};
use crate::plant::{DisturbanceValue, Plant, PlantState};
use crate::reference::{
    AltitudeRef, AltitudeReference, AltitudeSample, AttitudeRef, AttitudeReference, full_reference,
};
use crate::sensors::{NoiseDraw, SensorConfig, Sensors};

/// Step size, horizon and the runner's own guards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepParams {
    /// Fixed RK4 step `h` of the plant (s). Errata default 1e-4: residual steady errors are O(h).
    pub step_s: f64,
    /// Simulated horizon (s). Paper: 20.
    pub t_final_s: f64,
    /// Largest `|‖q‖ − 1|` accepted after one step, before renormalisation. 1e-6 is ~10⁹× the
    /// RK4 drift of the paper's scenario and still catches a blown-up rate.
    pub norm_drift_tol: f64,
}

/// Divergence bound on `|z|`, `|x|`, `|y|` (m): 1000 km. The paper's runs stay within metres, and
/// a run that leaves the atmosphere has diverged whatever the law.
pub const DIVERGENCE_POSITION_M: f64 = 1e6;
/// Divergence bound on `|ż|`, `|ẋ|`, `|ẏ|` (m/s): about 30 times the speed of sound.
pub const DIVERGENCE_SPEED_M_S: f64 = 1e4;
/// Divergence bound on each body rate `|ω_i|` (rad/s): ≈ 1600 rev/s. Hard aerobatics reach tens
/// of rad/s; the literal preset's initial torque kick stays below 100.
pub const DIVERGENCE_OMEGA_RAD_S: f64 = 1e4;

/// The divergence guard: the first quantity of a finite plant state beyond its bound (checked in
/// the order |z|, |x|/|y|, |ż|, |ẋ|/|ẏ|, |ω_i|), as the error that stops the run. The bounds are
/// far beyond anything a physical run reaches, so a run stopped here has numerically blown up
/// (e.g. a disturbance of 1e300 N) instead of "completing" at z = 1e297 m.
#[inline]
pub fn divergence(p: &PlantState) -> Option<SimErrorKind> {
    let over = |quantity: Quantity, vals: &[f64], bound: f64| {
        vals.iter()
            .find(|v| v.abs() > bound)
            .map(|&value| SimErrorKind::Diverged {
                quantity,
                value,
                bound,
            })
    };
    let w = &p.omega_rad_s;
    over(Quantity::Altitude, &[p.z_m], DIVERGENCE_POSITION_M)
        .or_else(|| over(Quantity::Horizontal, &p.xy_m, DIVERGENCE_POSITION_M))
        .or_else(|| over(Quantity::VerticalSpeed, &[p.zdot_m_s], DIVERGENCE_SPEED_M_S))
        .or_else(|| {
            over(
                Quantity::HorizontalSpeed,
                &p.xy_dot_m_s,
                DIVERGENCE_SPEED_M_S,
            )
        })
        .or_else(|| over(Quantity::BodyRate, &[w.x, w.y, w.z], DIVERGENCE_OMEGA_RAD_S))
}

/// How the controller is run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Inside the joint RK4 (the paper's continuous-time loop).
    Continuous,
    /// A discrete-time controller ticking every `steps_per_tick` plant steps.
    Sampled {
        /// Plant steps per tick (≥ 1): the tick period over `sim.step_s`.
        steps_per_tick: u64,
    },
}

/// The joint closed-loop state integrated by RK4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// The plant state.
    pub plant: PlantState,
    /// `q_d` propagated with (7).
    pub q_d: Quat<f64>,
    /// Controller state (integrated here in continuous mode; the last tick's in sampled mode).
    pub ctrl: AnyState,
    /// Rotor thrusts produced by lagging motors (N); unused without motor lag.
    pub motors_n: [f64; 4],
}

impl OdeState<f64> for JointState {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            plant: self.plant.add_scaled(k, &d.plant),
            q_d: self.q_d.add_scaled(k, &d.q_d),
            ctrl: self.ctrl.add_scaled(k, &d.ctrl),
            motors_n: core::array::from_fn(|i| self.motors_n[i] + k * d.motors_n[i]),
        }
    }

    /// In place, field by field, with [`add_scaled`](OdeState::add_scaled)'s arithmetic (the
    /// controller's state alone is over 300 bytes).
    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: f64, d: &Self) {
        self.plant = x.plant.add_scaled(k, &d.plant);
        self.q_d = x.q_d.add_scaled(k, &d.q_d);
        self.ctrl.set_scaled(&x.ctrl, k, &d.ctrl);
        for i in 0..4 {
            self.motors_n[i] = x.motors_n[i] + k * d.motors_n[i];
        }
    }

    /// In place: `self ← self + k · d`, with [`add_scaled`](OdeState::add_scaled)'s arithmetic.
    #[inline(always)]
    fn axpy(&mut self, k: f64, d: &Self) {
        self.plant = self.plant.add_scaled(k, &d.plant);
        self.q_d = self.q_d.add_scaled(k, &d.q_d);
        self.ctrl.axpy(k, &d.ctrl);
        for i in 0..4 {
            self.motors_n[i] += k * d.motors_n[i];
        }
    }
}

/// Everything known at the start of one step (stage 1), handed to observers.
#[derive(Clone, Copy, Debug)]
pub struct StepView<'a> {
    /// Step index (0 at t = 0).
    pub k: u64,
    /// Time at the start of the step, `k · dt` (s).
    pub t_s: f64,
    /// The joint state at the start of the step.
    pub state: &'a JointState,
    /// What the controller was given (in sampled mode: at the last tick).
    pub input: &'a Truth,
    /// Held sign terms: attitude axes 1–3, altitude (0 for smooth laws).
    pub hold: &'a AnyHold,
    /// The command the law gave for this step (sampled mode: held since the last tick).
    pub command: &'a Command<f64>,
    /// The law's diagnostics of that evaluation.
    pub diag: &'a CommonDiag,
    /// Rotor thrusts produced (N): the motors' state with lag, else the (limited) commanded
    /// thrusts; unconstrained (94)/R11 for ideal actuators.
    pub rotor_n: [f64; 4],
    /// Rotor thrusts commanded after the saturation policy (N).
    pub rotor_cmd_n: [f64; 4],
    /// Whether the command was saturated.
    pub saturated: bool,
    /// The disturbances at `t_s`.
    pub disturbance: &'a DisturbanceValue,
    /// The altitude reference at `t_s`.
    pub altitude_ref: &'a AltitudeSample,
    /// `ω_d(t_s)` of (89)/(91) (rad/s).
    pub omega_d_rad_s: &'a Vector3<f64>,
}

/// What an observer is told before the first step of a run.
#[derive(Clone, Copy, Debug)]
pub struct StartView<'a> {
    /// The run.
    pub sim: &'a Simulation,
    /// Steps to the horizon (the run takes them unless a guard stops it).
    pub steps: u64,
}

/// Watches a run (argmin's observer): [`on_start`](Self::on_start) once, then
/// [`on_step`](Self::on_step) at the start of each step `k = 0, 1, …` (`k = n` is the final
/// time), then [`on_finish`](Self::on_finish) once with the outcome, also when a guard stopped
/// the run. Both engines ([`Simulation::run`], [`crate::batch::Batch::run`] per lane) make the
/// same calls.
pub trait Observer {
    /// Before the first step (default: nothing).
    fn on_start(&mut self, _start: &StartView<'_>) {}
    /// At the start of each step.
    fn on_step(&mut self, view: &StepView<'_>);
    /// After the last step, completed or stopped (default: nothing).
    fn on_finish(&mut self, _outcome: &RunOutcome) {}
}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn on_start(&mut self, s: &StartView<'_>) {
        self.0.on_start(s);
        self.1.on_start(s);
    }
    fn on_step(&mut self, v: &StepView<'_>) {
        self.0.on_step(v);
        self.1.on_step(v);
    }
    fn on_finish(&mut self, o: &RunOutcome) {
        self.0.on_finish(o);
        self.1.on_finish(o);
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn on_start(&mut self, s: &StartView<'_>) {
        (**self).on_start(s)
    }
    fn on_step(&mut self, v: &StepView<'_>) {
        (**self).on_step(v)
    }
    fn on_finish(&mut self, o: &RunOutcome) {
        (**self).on_finish(o)
    }
}

/// An observer that keeps nothing.
pub struct NoObserver;
impl Observer for NoObserver {
    fn on_step(&mut self, _: &StepView<'_>) {}
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunOutcome {
    /// RK4 steps taken.
    pub steps: u64,
    /// Time reached (s): `t_final_s` when the run completed.
    pub t_end_s: f64,
    /// The guard that stopped the run, if one did.
    pub error: Option<SimError>,
    /// Wall time of the integration loop (observers included) (s).
    pub integrate_seconds: f64,
}

impl RunOutcome {
    /// A run that reached `t_final_s` in `steps` steps of `step_s`.
    pub fn completed(steps: u64, step_s: f64, integrate_seconds: f64) -> Self {
        Self {
            steps,
            t_end_s: steps as f64 * step_s,
            error: None,
            integrate_seconds,
        }
    }

    /// A run stopped at `t_s` after `steps` steps by the guard `kind`.
    pub fn stopped(steps: u64, t_s: f64, kind: SimErrorKind, integrate_seconds: f64) -> Self {
        Self {
            steps,
            t_end_s: t_s,
            error: Some(SimError { t_s, kind }),
            integrate_seconds,
        }
    }
}

/// A closed-loop simulation of the paper's scenario structure. Built (and validated) only by
/// `Scenario::build`; read through its accessors.
#[derive(Clone, Copy, Debug)]
pub struct Simulation {
    pub(crate) plant: Plant,
    pub(crate) controller: AnyLaw,
    pub(crate) mixer: QuadMixer<f64>,
    pub(crate) actuators: Actuators,
    pub(crate) attitude_ref: AttitudeRef,
    pub(crate) altitude_ref: AltitudeRef,
    pub(crate) disturbances: Disturbances,
    pub(crate) initial: PlantState,
    pub(crate) step: StepParams,
    pub(crate) mode: Mode,
    pub(crate) sensors: SensorConfig,
    pub(crate) seed: u64,
}

impl Simulation {
    /// The plant (1)/(87).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The control law.
    pub fn controller(&self) -> &AnyLaw {
        &self.controller
    }

    /// The mixer (94).
    pub fn mixer(&self) -> &QuadMixer<f64> {
        &self.mixer
    }

    /// Rotor limits, saturation policy and motor lag.
    pub fn actuators(&self) -> &Actuators {
        &self.actuators
    }

    /// The attitude reference (89), (91); q_d by (7).
    pub fn attitude_ref(&self) -> &AttitudeRef {
        &self.attitude_ref
    }

    /// The altitude reference (90).
    pub fn altitude_ref(&self) -> &AltitudeRef {
        &self.altitude_ref
    }

    /// The disturbances (92).
    pub fn disturbances(&self) -> &Disturbances {
        &self.disturbances
    }

    /// The initial state.
    pub fn initial(&self) -> &PlantState {
        &self.initial
    }

    /// Step size, horizon and the runner's own guards.
    pub fn step(&self) -> &StepParams {
        &self.step
    }

    /// How the controller runs.
    pub fn mode(&self) -> &Mode {
        &self.mode
    }

    /// The sensor model.
    pub fn sensors(&self) -> &SensorConfig {
        &self.sensors
    }

    /// Seed of the sensor noise stream.
    pub fn seed(&self) -> u64 {
        self.seed
    }
}

/// Everything that depends on time alone. RK4 evaluates it at three distinct times per step
/// (t, t + h/2 twice, t + h), and t + h is the next step's t, so it is computed twice per step.
#[derive(Clone, Copy)]
struct Exogenous {
    omega_d: Vector3<f64>,
    omega_d_dot: Vector3<f64>,
    alt: AltitudeSample,
    dist: DisturbanceValue,
}

/// The part of the joint state that the plant step integrates by itself in sampled-data mode
/// (the controller's state is advanced by its own ticks there).
#[derive(Clone, Copy)]
struct World {
    plant: PlantState,
    q_d: Quat<f64>,
    motors_n: [f64; 4],
}

impl JointState {
    /// The world part of the joint state (the plant, `q_d` and the motors; not the controller).
    #[inline(always)]
    fn world(&self) -> World {
        World {
            plant: self.plant,
            q_d: self.q_d,
            motors_n: self.motors_n,
        }
    }
}

impl OdeState<f64> for World {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            plant: self.plant.add_scaled(k, &d.plant),
            q_d: self.q_d.add_scaled(k, &d.q_d),
            motors_n: core::array::from_fn(|i| self.motors_n[i] + k * d.motors_n[i]),
        }
    }
}

/// One tick of a sampled law.
type AnyTick = quadctl_core::Tick<f64, CommonDiag, AnyHold>;

impl Simulation {
    #[inline]
    fn exogenous(&self, t: f64) -> Exogenous {
        let (omega_d, omega_d_dot) = self.attitude_ref.rates(t);
        Exogenous {
            omega_d,
            omega_d_dot,
            alt: self.altitude_ref.at(t),
            dist: self.disturbances.at(t),
        }
    }

    /// Everything known at an instant: the measurement of attitude and altitude, the true rates
    /// and the reference. Each law takes from it only what its input type declares.
    #[inline]
    fn input(
        ex: &Exogenous,
        meas: OutputMeasurement<f64>,
        plant: &PlantState,
        q_d: &Quat<f64>,
    ) -> Truth {
        Truth::new(
            meas,
            plant,
            full_reference(q_d, &ex.omega_d, &ex.omega_d_dot, &ex.alt),
        )
    }

    #[inline]
    fn measure(sensors: &Sensors, plant: &PlantState, noise: &NoiseDraw) -> OutputMeasurement<f64> {
        sensors.corrupt(&plant.q, plant.z_m, noise)
    }

    /// Derivative of the world part of the joint state at one stage, given the command, and the
    /// commanded rotor thrusts when the actuators are not ideal.
    #[inline(always)]
    fn world_rate(
        &self,
        w: &World,
        ex: &Exogenous,
        cmd: &Command<f64>,
        rotor_cmd_n: Option<&[f64; 4]>,
    ) -> World {
        let a = &self.actuators;
        let (wrench, motors_n) = match rotor_cmd_n {
            None => (*cmd, [0.0; 4]),
            Some(f_cmd) if a.time_constant_s > 0.0 => {
                (self.mixer.wrench(&w.motors_n), a.rate(&w.motors_n, f_cmd))
            }
            Some(f_cmd) => (self.mixer.wrench(f_cmd), [0.0; 4]),
        };
        World {
            plant: self.plant.derivative(&w.plant, &wrench, &ex.dist),
            q_d: w.q_d.kinematics(&ex.omega_d),
            motors_n,
        }
    }

    /// [`world_rate`](Self::world_rate) written to the world part of `d` (its controller part
    /// is the law's).
    #[inline(always)]
    fn world_rate_into(
        &self,
        x: &JointState,
        ex: &Exogenous,
        cmd: &Command<f64>,
        rotor_cmd_n: Option<&[f64; 4]>,
        d: &mut JointState,
    ) {
        let w = self.world_rate(&x.world(), ex, cmd, rotor_cmd_n);
        d.plant = w.plant;
        d.q_d = w.q_d;
        d.motors_n = w.motors_n;
    }

    /// One continuous-mode stage: the controller evaluated at the stage (with the step's held
    /// terms and noise draw), then the joint derivative, written to `d`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn stage(
        &self,
        sensors: &Sensors,
        hold: &AnyHold,
        noise: &NoiseDraw,
        t: f64,
        ex: &Exogenous,
        x: &JointState,
        d: &mut JointState,
    ) -> Result<(), SimError> {
        let input = Self::input(
            ex,
            Self::measure(sensors, &x.plant, noise),
            &x.plant,
            &x.q_d,
        );
        let command = self
            .controller
            .stage_into(&x.ctrl, &input, hold, &mut d.ctrl)
            .map_err(|e| SimError {
                t_s: t,
                kind: e.into(),
            })?;
        let f = (!self.actuators.is_ideal()).then(|| self.actuators.command(&command).0);
        self.world_rate_into(x, ex, &command, f.as_ref(), d);
        Ok(())
    }

    /// Sensor samples per controller tick: `sensors.rate_hz / controller.rate_hz` when the
    /// sensors are faster than a sampled controller (validation makes it a whole number that
    /// divides the tick's plant steps), else 1.
    pub fn sensor_oversampling(&self) -> u32 {
        match self.mode {
            Mode::Sampled { steps_per_tick } => {
                let n = self.sensors.rate_hz * steps_per_tick as f64 * self.step.step_s;
                if n > 1.0 + 1e-9 { n.round() as u32 } else { 1 }
            }
            Mode::Continuous => 1,
        }
    }

    /// Number of steps for the horizon.
    pub fn step_count(&self) -> u64 {
        (self.step.t_final_s / self.step.step_s).round() as u64
    }

    super::isa_dispatch! {
        /// Runs the closed loop to `t_final_s` or to the first guard that trips, with the
        /// observer's three calls (see [`Observer`]). Uses AVX2 where the CPU has it (detected at
        /// run time; the same bits either way, since no operation is fused or reordered), as
        /// [`crate::batch::Batch::run`] does.
        (&mut O) -> RunOutcome
    }

    #[inline(always)]
    fn run_impl<O: Observer>(&self, obs: &mut O) -> RunOutcome {
        obs.on_start(&StartView {
            sim: self,
            steps: self.step_count(),
        });
        let outcome = self.integrate(obs);
        obs.on_finish(&outcome);
        outcome
    }

    /// [`Simulation::run`] between the observer's start and finish: per step, the law at the
    /// start of the step ([`Simulation::law_step`]), the runner guards the law declared, the
    /// observer, RK4 over the step ([`Simulation::advance`]) and the state checks
    /// ([`Simulation::settle`]).
    #[inline(always)]
    fn integrate<O: Observer>(&self, obs: &mut O) -> RunOutcome {
        let start = Instant::now();
        let h = self.step.step_s;
        let n = self.step_count();
        let fail = |t_s: f64, kind: SimErrorKind, steps: u64| {
            RunOutcome::stopped(steps, t_s, kind, start.elapsed().as_secs_f64())
        };
        let ctl = &self.controller;
        let mut sensors =
            Sensors::new(&self.sensors, self.seed).with_oversampling(self.sensor_oversampling());
        let q_d0 = self.attitude_ref.q_d0();
        let plant0 = PlantState {
            q: self.initial.q.normalized().unwrap_or(self.initial.q),
            ..self.initial
        };
        let mut ex0 = self.exogenous(0.0);
        let mut x = JointState {
            plant: plant0,
            q_d: q_d0,
            ctrl: AnyState::Stateless,
            motors_n: [0.0; 4],
        };
        // The noise of step 0, drawn here so that the initial state sees the same measurement.
        let noise0 = sensors.draw();
        let input0 = Self::input(
            &ex0,
            Self::measure(&sensors, &plant0, &noise0),
            &plant0,
            &q_d0,
        );
        x.ctrl = match ctl.initial_state(&input0) {
            Ok(c) => c,
            Err(e) => return fail(0.0, e.into(), 0),
        };
        let mut lp = LoopState {
            // Oversampling sensors take a sample every `steps_per_sample` plant steps.
            steps_per_sample: match self.mode {
                Mode::Sampled { steps_per_tick } => {
                    steps_per_tick / u64::from(sensors.oversampling())
                }
                Mode::Continuous => 0,
            },
            sensors,
            noise0: Some(noise0),
            sampled: Sampled::new(*ctl),
            held: None,
        };
        let mut first = true;
        // The stages' derivative (`d.ctrl` written by the law at each step start) and the next
        // state; every component is written before it is read.
        let (mut d, mut next) = (x, x);
        // Runner-level guards are the law's own declaration (a smooth law is not stopped by
        // another law's singularity).
        let e0_flip = ctl.runner_guards().e0_sign_flip;
        let mut e0_prev: Option<f64> = None;
        for k in 0..=n {
            let t = k as f64 * h;
            let law = match self.law_step(k, t, &ex0, &mut x, &mut lp, &mut d.ctrl) {
                Ok(v) => v,
                Err(kind) => return fail(t, kind, k),
            };
            let (rotor_cmd_n, saturated) = self.actuators.command(&law.command);
            if first {
                // Motors start at the first commanded thrusts (the vehicle is armed at t = 0).
                x.motors_n = rotor_cmd_n;
                first = false;
            }
            if let Err(kind) = e0_flip_check(e0_flip, &mut e0_prev, law.diag.e_q.w) {
                return fail(t, kind, k);
            }
            let rotor_n = if self.actuators.time_constant_s > 0.0 {
                x.motors_n
            } else {
                rotor_cmd_n
            };
            obs.on_step(&StepView {
                k,
                t_s: t,
                state: &x,
                input: &law.input,
                hold: &law.hold,
                command: &law.command,
                diag: &law.diag,
                rotor_n,
                rotor_cmd_n,
                saturated,
                disturbance: &ex0.dist,
                altitude_ref: &ex0.alt,
                omega_d_rad_s: &ex0.omega_d,
            });
            if k == n {
                break;
            }
            let t_next = (k + 1) as f64 * h;
            let ex1 = self.exogenous(t_next);
            if let Err(e) = self.advance(
                &x,
                &law,
                &rotor_cmd_n,
                (t, t_next),
                (&ex0, &ex1),
                &lp.sensors,
                (&mut d, &mut next),
            ) {
                return fail(e.t_s, e.kind, k);
            }
            if let Err(kind) = self.settle(&mut next) {
                return fail(t_next, kind, k + 1);
            }
            x = next;
            ex0 = ex1;
        }
        RunOutcome::completed(n, h, start.elapsed().as_secs_f64())
    }

    /// The law at the start of step `k`: in continuous mode evaluated on this step's
    /// measurement, its state derivative written to `dctrl`; in sampled mode a tick every
    /// `steps_per_tick` steps (its state shown in `x.ctrl`), the held command in between, and
    /// the oversampling sensors' samples.
    #[inline(always)]
    fn law_step(
        &self,
        k: u64,
        t: f64,
        ex0: &Exogenous,
        x: &mut JointState,
        lp: &mut LoopState,
        dctrl: &mut AnyState,
    ) -> Result<LawStep, SimErrorKind> {
        let ctl = &self.controller;
        match self.mode {
            Mode::Continuous => {
                let noise = lp.noise0.take().unwrap_or_else(|| lp.sensors.draw());
                let input = Self::input(
                    ex0,
                    Self::measure(&lp.sensors, &x.plant, &noise),
                    &x.plant,
                    &x.q_d,
                );
                let (hold, command, diag) = ctl.start_into(&x.ctrl, &input, dctrl)?;
                Ok(LawStep {
                    input,
                    command,
                    diag,
                    hold,
                    noise,
                })
            }
            Mode::Sampled { steps_per_tick } => {
                let h = self.step.step_s;
                if k.is_multiple_of(steps_per_tick) {
                    let meas = lp.sensors.at_tick(t, &x.plant.q, x.plant.z_m);
                    let input = Self::input(ex0, meas, &x.plant, &x.q_d);
                    let tick = lp.sampled.step(&input, steps_per_tick as f64 * h)?;
                    lp.held = Some((input, tick));
                    // The controller's state lives in `sampled`; show the latest tick's.
                    if let Some(c) = lp.sampled.state() {
                        x.ctrl = *c;
                    }
                } else if lp.sensors.oversampling() > 1 && k.is_multiple_of(lp.steps_per_sample) {
                    lp.sensors.oversample(&x.plant.q, x.plant.z_m);
                }
                let (input, tick) = lp.held.expect("ticked at k = 0");
                Ok(LawStep {
                    input,
                    command: tick.command,
                    diag: tick.diag,
                    hold: tick.hold,
                    noise: NoiseDraw::default(),
                })
            }
        }
    }

    /// RK4 over `[t, t + h]` into `next`: the joint state with the law at every stage
    /// (continuous mode; `d.ctrl` holds the law's state derivative at the step start, `d` is
    /// the stages' scratch), or the plant, q_d and motors with the command held
    /// (sampled mode; the controller's state moves at its ticks).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn advance(
        &self,
        x: &JointState,
        law: &LawStep,
        rotor_cmd_n: &[f64; 4],
        (t, t_next): (f64, f64),
        (ex0, ex1): (&Exogenous, &Exogenous),
        sensors: &Sensors,
        (d, next): (&mut JointState, &mut JointState),
    ) -> Result<(), SimError> {
        let h = self.step.step_s;
        let ex_half = self.exogenous(t + 0.5 * h);
        let f_cmd = (!self.actuators.is_ideal()).then_some(rotor_cmd_n);
        // The time and exogenous signals of each stage (stage 4 on the grid, (k + 1)·h).
        let at = |s: Stage| match s {
            Stage::Start => (t, ex0),
            Stage::Mid => (t + 0.5 * h, &ex_half),
            Stage::End => (t_next, ex1),
        };
        let command = &law.command;
        match self.mode {
            Mode::Continuous => {
                self.world_rate_into(x, ex0, command, f_cmd, d);
                rk4_step_in_place(
                    x,
                    h,
                    d,
                    next,
                    #[inline(always)]
                    |s, xs, d| {
                        let (ts, ex) = at(s);
                        self.stage(sensors, &law.hold, &law.noise, ts, ex, xs, d)
                    },
                )
            }
            Mode::Sampled { .. } => {
                let w = World {
                    plant: x.plant,
                    q_d: x.q_d,
                    motors_n: x.motors_n,
                };
                let Ok(wn) = rk4_step(
                    &w,
                    h,
                    None,
                    #[inline(always)]
                    |s, ws| Ok::<_, Infallible>(self.world_rate(ws, at(s).1, command, f_cmd)),
                );
                *next = JointState {
                    plant: wn.plant,
                    q_d: wn.q_d,
                    motors_n: wn.motors_n,
                    ctrl: x.ctrl,
                };
                Ok(())
            }
        }
    }

    /// After a step: a non-finite or diverged state stops the run, and q, q_d are renormalised
    /// unless one step moved their norm by more than the tolerance.
    #[inline(always)]
    fn settle(&self, xn: &mut JointState) -> Result<(), SimErrorKind> {
        // A finite sum of the components is a finite state; the exact test only where it is not.
        let plant_finite = xn.plant.finiteness_sum().is_finite() || xn.plant.is_finite();
        if !plant_finite || !xn.q_d.to_array().iter().all(|v| v.is_finite()) {
            return Err(SimErrorKind::NonFiniteState);
        }
        if let Some(kind) = divergence(&xn.plant) {
            return Err(kind);
        }
        for (which, q) in [(Which::Q, &mut xn.plant.q), (Which::Qd, &mut xn.q_d)] {
            let nrm = q.norm();
            let drift = (nrm - 1.0).abs();
            if drift > self.step.norm_drift_tol {
                return Err(SimErrorKind::NormDrift {
                    which,
                    drift,
                    tol: self.step.norm_drift_tol,
                });
            }
            *q = q.scale(1.0 / nrm);
        }
        Ok(())
    }
}

/// The runner guard `e0_sign_flip` a law declared (`at`; none for a smooth law): `e0` of (8)
/// changing sign since the last evaluation `prev` stops the run. Updates `prev`.
#[inline(always)]
pub(crate) fn e0_flip_check(
    at: Option<quadctl_core::AttitudeSingularity>,
    prev: &mut Option<f64>,
    e0: f64,
) -> Result<(), SimErrorKind> {
    let Some(at) = at else { return Ok(()) };
    if let Some(before) = *prev
        && before * e0 < 0.0
    {
        return Err(SimErrorKind::E0SignFlip {
            before,
            after: e0,
            at,
        });
    }
    *prev = Some(e0);
    Ok(())
}

/// What the law gave at the start of a step.
struct LawStep {
    input: Truth,
    command: Command<f64>,
    diag: CommonDiag,
    hold: AnyHold,
    /// The step's sensor noise draw, held over its stages (continuous mode).
    noise: NoiseDraw,
}

/// The loop's own state besides the joint state.
struct LoopState {
    sensors: Sensors,
    steps_per_sample: u64,
    /// The noise of step 0, drawn before the initial state.
    noise0: Option<NoiseDraw>,
    /// Sampled mode: the controller, its last input and its held output.
    sampled: Sampled<f64, AnyLaw>,
    held: Option<(Truth, AnyTick)>,
}
