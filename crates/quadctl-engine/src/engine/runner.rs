//! A closed-loop run: what it is ([`Simulation`], validated by `Scenario::build`), what its
//! observers are shown ([`StepView`], [`Observer`]) and how it ends ([`RunOutcome`]). Its loop is
//! the lock-step engine's ([`crate::batch`]) at width 1: fixed-step classical RK4 on the joint
//! state (plant, `q_d`, controller, motors), exactly as the errata file prescribes for the
//! continuous-time loop:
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
//! The engine owns cadence and stop reasons; what is kept of a run is decided by an
//! [`Observer`] (argmin's Executor/Observer split). A guard that trips stops the run with a
//! [`SimError`] while everything observed up to that point is kept.

use nalgebra::Vector3;
use quadctl_core::{Command, QuadMixer, Quat};

use crate::actuators::Actuators;
use crate::disturbance::Disturbances;
use crate::error::{Quantity, SimError, SimErrorKind};
use crate::law::{AnyHold, AnyLaw, AnyState, CommonDiag, SensorReading};
use crate::plant::{DisturbanceValue, Plant, PlantState};
use crate::reference::{AltitudeRef, AltitudeSample, AttitudeRef};
use crate::sensors::SensorConfig;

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
    pub input: &'a SensorReading,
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
    /// The position trajectory's flat reference at `t_s`, for a run that flies one (a detail:
    /// current where the observer reads the details, see [`Observer::reads_details`]).
    pub position_ref: Option<&'a quadctl_core::position::FlatSample<f64>>,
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
    /// Whether [`on_step`](Self::on_step) at step `k` reads the law's state
    /// (`view.state.ctrl`; default: at every step). The engine copies a lane's law state (for
    /// the paper's law, 50 numbers) into its view only at the steps where an observer reads
    /// it; at other steps `view.state.ctrl` is not current.
    fn reads_law_state(&self, _k: u64) -> bool {
        true
    }
    /// Whether [`on_step`](Self::on_step) at step `k` reads the view's details — `input`,
    /// `diag` and `disturbance` (default: at every step). The engine extracts a lane's details
    /// from the lanes only at the steps where an observer reads them; at other steps they are
    /// not current. Everything else in the view (`k`, `t_s`, the plant, `q_d` and motors of
    /// `state`, `hold`, `command`, the rotor thrusts, `saturated` and the shared references) is
    /// current at every step.
    fn reads_details(&self, _k: u64) -> bool {
        true
    }
    /// Whether [`reads_details`](Self::reads_details) holds at a step of `ks` (the steps until
    /// the engine's next evaluation: it asks once per evaluation, not once per step). It must
    /// equal `ks.any(|k| self.reads_details(k))`, the default; an observer that reads the
    /// details on a grid answers in closed form.
    fn reads_details_in(&self, ks: core::ops::Range<u64>) -> bool {
        ks.into_iter().any(|k| self.reads_details(k))
    }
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
    fn reads_law_state(&self, k: u64) -> bool {
        self.0.reads_law_state(k) || self.1.reads_law_state(k)
    }
    fn reads_details(&self, k: u64) -> bool {
        self.0.reads_details(k) || self.1.reads_details(k)
    }
    fn reads_details_in(&self, ks: core::ops::Range<u64>) -> bool {
        self.0.reads_details_in(ks.clone()) || self.1.reads_details_in(ks)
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
    fn reads_law_state(&self, k: u64) -> bool {
        (**self).reads_law_state(k)
    }
    fn reads_details(&self, k: u64) -> bool {
        (**self).reads_details(k)
    }
    fn reads_details_in(&self, ks: core::ops::Range<u64>) -> bool {
        (**self).reads_details_in(ks)
    }
}

/// An observer that keeps nothing.
pub struct NoObserver;
impl Observer for NoObserver {
    fn on_step(&mut self, _: &StepView<'_>) {}
    fn reads_law_state(&self, _: u64) -> bool {
        false
    }
    fn reads_details(&self, _: u64) -> bool {
        false
    }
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
#[derive(Clone, Debug)]
pub struct Simulation {
    pub(crate) plant: Plant,
    pub(crate) controller: AnyLaw,
    pub(crate) mixer: QuadMixer<f64>,
    pub(crate) actuators: Actuators,
    pub(crate) attitude_ref: AttitudeRef,
    pub(crate) altitude_ref: AltitudeRef,
    /// The position trajectory of a full-pose law (built once, shared by the clones of a
    /// campaign's runs).
    pub(crate) trajectory: Option<std::sync::Arc<crate::trajectory::Trajectory>>,
    pub(crate) disturbances: Disturbances,
    pub(crate) initial: PlantState,
    pub(crate) step: StepParams,
    pub(crate) mode: Mode,
    pub(crate) sensors: SensorConfig,
    pub(crate) seed: u64,
}

/// The parts of a [`Simulation`], as `quadctl_sim::Scenario::build` makes them from a validated
/// scenario (the engine takes them as given: build runs from a scenario, not by hand).
#[doc(hidden)]
pub struct SimulationParts {
    /// The plant (1)/(87).
    pub plant: Plant,
    /// The control law.
    pub controller: AnyLaw,
    /// The mixer (94).
    pub mixer: QuadMixer<f64>,
    /// Rotor limits, saturation policy and motor lag.
    pub actuators: Actuators,
    /// The attitude reference (89), (91).
    pub attitude_ref: AttitudeRef,
    /// The altitude reference (90).
    pub altitude_ref: AltitudeRef,
    /// The position trajectory of a full-pose law (built once, shared by the clones of a
    /// campaign's runs).
    pub trajectory: Option<std::sync::Arc<crate::trajectory::Trajectory>>,
    /// The disturbances (92).
    pub disturbances: Disturbances,
    /// The initial plant state.
    pub initial: PlantState,
    /// Step, horizon and the runner's tolerances.
    pub step: StepParams,
    /// Continuous or sampled-data control.
    pub mode: Mode,
    /// The sensor models.
    pub sensors: SensorConfig,
    /// The seed of the sensors' noise streams.
    pub seed: u64,
}

impl From<SimulationParts> for Simulation {
    fn from(p: SimulationParts) -> Self {
        Self {
            plant: p.plant,
            controller: p.controller,
            mixer: p.mixer,
            actuators: p.actuators,
            attitude_ref: p.attitude_ref,
            altitude_ref: p.altitude_ref,
            trajectory: p.trajectory,
            disturbances: p.disturbances,
            initial: p.initial,
            step: p.step,
            mode: p.mode,
            sensors: p.sensors,
            seed: p.seed,
        }
    }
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

    /// The position trajectory (a full-pose law's reference), if the run flies one.
    pub fn trajectory(&self) -> Option<&crate::trajectory::Trajectory> {
        self.trajectory.as_deref()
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

impl Simulation {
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

    /// Runs the closed loop to `t_final_s` or to the first guard that trips, with the
    /// observer's three calls (see [`Observer`]). The run is the lock-step engine at width 1
    /// ([`crate::batch::Batch`]`<f64>`): a run alone and a lane of a campaign are one code path,
    /// so they give the same bits. Uses AVX2 where the CPU has it (detected at run time; the
    /// same bits either way: [`crate::batch::EngineLane`]).
    pub fn run<O: Observer>(&self, obs: &mut O) -> RunOutcome {
        self.alone().run(core::slice::from_mut(obs)).remove(0)
    }

    /// [`Simulation::run`] built for the target's baseline instruction set (SSE2 on x86-64),
    /// whatever the CPU supports; tested to give the same bits.
    pub fn run_portable<O: Observer>(&self, obs: &mut O) -> RunOutcome {
        self.alone()
            .run_portable(core::slice::from_mut(obs))
            .remove(0)
    }

    /// This run as a batch of its own.
    fn alone(&self) -> crate::batch::Batch<f64> {
        // A built `Simulation` is valid, and a batch of one run is always compatible with
        // itself in its own precision.
        crate::batch::Batch::<f64>::new(core::slice::from_ref(self))
            .expect("a built run is a batch of its own")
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
