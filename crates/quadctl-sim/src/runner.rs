//! The closed-loop runner: fixed-step classical RK4 on the joint state (plant, `q_d`, controller),
//! exactly as the errata file prescribes:
//!
//! * `sgn(·)` terms are evaluated once at the start of each step and held over its four stages
//!   (a `1/h` Hz switching element); every other term is evaluated at each stage;
//! * `q` and `q_d` are renormalised after each step;
//! * the command logged at a step is the stage-1 command, the one that was integrated.
//!
//! The runner owns cadence and stop reasons; what is kept of a run is decided by an
//! [`Observer`] (argmin's Executor/Observer split). A guard that trips stops the run with a
//! [`SimError`] while everything observed up to that point is kept.

use std::time::Instant;

use nalgebra::Vector3;
use quadctl_core::controller::Controller;
use quadctl_core::ode::{OdeState, rk4_combine};
use quadctl_core::ofb::{
    OfbDiag, OfbInput, OfbState, OutputMeasurement, SwitchHold, TrackingReference, Xian2015Ofb,
};
use quadctl_core::{Command, QuadMixer, Quat};

use crate::disturbance::Disturbances;
use crate::error::{SimError, SimErrorKind, Which};
use crate::plant::{DisturbanceValue, Plant, PlantState};
use crate::reference::{
    AltitudeRef, AltitudeReference, AltitudeSample, AttitudeRef, AttitudeReference,
};

/// Step size, horizon and the runner's own guards.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepParams {
    /// Fixed RK4 step `h` (s). Errata default 1e-4: residual steady errors are O(h).
    pub step_s: f64,
    /// Simulated horizon (s). Paper: 20.
    pub t_final_s: f64,
    /// Largest `|‖q‖ − 1|` accepted after one step, before renormalisation. 1e-6 is ~10⁹× the
    /// RK4 drift of the paper's scenario and still catches a blown-up rate.
    pub norm_drift_tol: f64,
}

/// The joint closed-loop state integrated by RK4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    pub plant: PlantState,
    /// `q_d` propagated with (7).
    pub q_d: Quat<f64>,
    pub ctrl: OfbState<f64>,
}

impl OdeState<f64> for JointState {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            plant: self.plant.add_scaled(k, &d.plant),
            q_d: self.q_d.add_scaled(k, &d.q_d),
            ctrl: self.ctrl.add_scaled(k, &d.ctrl),
        }
    }
}

/// Everything known at the start of one step (stage 1), handed to observers.
#[derive(Clone, Copy, Debug)]
pub struct StepView<'a> {
    pub k: u64,
    pub t_s: f64,
    pub state: &'a JointState,
    pub input: &'a OfbInput<f64>,
    pub hold: &'a SwitchHold<f64>,
    pub command: &'a Command<f64>,
    pub diag: &'a OfbDiag<f64>,
    /// Rotor thrusts of (94)/R11 for `command` (N), unconstrained.
    pub rotor_n: [f64; 4],
    pub disturbance: &'a DisturbanceValue,
    pub altitude_ref: &'a AltitudeSample,
    pub omega_d_rad_s: &'a Vector3<f64>,
}

/// Watches a run, one call per step (and one at the final time).
pub trait Observer {
    fn observe(&mut self, view: &StepView<'_>);
}

impl<A: Observer, B: Observer> Observer for (A, B) {
    fn observe(&mut self, v: &StepView<'_>) {
        self.0.observe(v);
        self.1.observe(v);
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn observe(&mut self, v: &StepView<'_>) {
        (**self).observe(v)
    }
}

/// An observer that keeps nothing.
pub struct NoObserver;
impl Observer for NoObserver {
    fn observe(&mut self, _: &StepView<'_>) {}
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

/// A closed-loop simulation of the paper's scenario structure.
#[derive(Clone, Copy, Debug)]
pub struct Simulation {
    pub plant: Plant,
    pub controller: Xian2015Ofb<f64>,
    pub mixer: QuadMixer<f64>,
    pub attitude_ref: AttitudeRef,
    pub altitude_ref: AltitudeRef,
    pub disturbances: Disturbances,
    pub initial: PlantState,
    pub step: StepParams,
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

    /// What the controller is given: attitude and altitude of the plant, the reference. No ω, no ż.
    #[inline]
    fn input(ex: &Exogenous, plant: &PlantState, q_d: &Quat<f64>) -> OfbInput<f64> {
        OfbInput {
            meas: OutputMeasurement {
                q: plant.q,
                z_m: plant.z_m,
            },
            reference: TrackingReference {
                q_d: *q_d,
                omega_d_rad_s: ex.omega_d,
                omega_d_dot_rad_s2: ex.omega_d_dot,
                z_d_m: ex.alt.z_m,
            },
        }
    }

    #[inline]
    fn derivative(
        &self,
        x: &JointState,
        ex: &Exogenous,
        cmd: &Command<f64>,
        dctrl: OfbState<f64>,
    ) -> JointState {
        JointState {
            plant: self.plant.derivative(&x.plant, cmd, &ex.dist),
            q_d: x.q_d.kinematics(&ex.omega_d),
            ctrl: dctrl,
        }
    }

    /// Number of steps for the horizon.
    pub fn step_count(&self) -> u64 {
        (self.step.t_final_s / self.step.step_s).round() as u64
    }

    /// Runs the closed loop to `t_final_s` or to the first guard that trips.
    pub fn run<O: Observer>(&self, obs: &mut O) -> RunOutcome {
        let start = Instant::now();
        let h = self.step.step_s;
        let n = self.step_count();
        let fail = |t_s: f64, kind: SimErrorKind, steps: u64| RunOutcome {
            steps,
            t_end_s: t_s,
            error: Some(SimError { t_s, kind }),
            integrate_seconds: start.elapsed().as_secs_f64(),
        };

        let q_d0 = self.attitude_ref.q_d0();
        let plant0 = PlantState {
            q: self.initial.q.normalized().unwrap_or(self.initial.q),
            ..self.initial
        };
        let mut ex0 = self.exogenous(0.0);
        let ctrl0 = match self
            .controller
            .initial_state(&Self::input(&ex0, &plant0, &q_d0))
        {
            Ok(c) => c,
            Err(e) => return fail(0.0, e.into(), 0),
        };
        let mut x = JointState {
            plant: plant0,
            q_d: q_d0,
            ctrl: ctrl0,
        };
        let ctl = &self.controller;
        let mut e0_prev: Option<f64> = None;
        for k in 0..=n {
            let t = k as f64 * h;
            let in1 = Self::input(&ex0, &x.plant, &x.q_d);
            let hold = ctl.hold(&x.ctrl, &in1);
            let e1 = match ctl.eval(&x.ctrl, &in1, &hold) {
                Ok(e) => e,
                Err(e) => return fail(t, e.into(), k),
            };
            let e0 = e1.diag.e_q.w;
            if let Some(prev) = e0_prev
                && prev * e0 < 0.0
            {
                return fail(
                    t,
                    SimErrorKind::E0SignFlip {
                        before: prev,
                        after: e0,
                    },
                    k,
                );
            }
            e0_prev = Some(e0);
            obs.observe(&StepView {
                k,
                t_s: t,
                state: &x,
                input: &in1,
                hold: &hold,
                command: &e1.command,
                diag: &e1.diag,
                rotor_n: self.mixer.allocate(&e1.command),
                disturbance: &ex0.dist,
                altitude_ref: &ex0.alt,
                omega_d_rad_s: &ex0.omega_d,
            });
            if k == n {
                break;
            }
            let k1 = self.derivative(&x, &ex0, &e1.command, e1.derivative);
            let t_next = (k + 1) as f64 * h;
            let (ex_half, ex1) = (self.exogenous(t + 0.5 * h), self.exogenous(t_next));
            let stage = |tk: f64, ex: &Exogenous, xk: JointState| -> Result<JointState, SimError> {
                let input = Self::input(ex, &xk.plant, &xk.q_d);
                let e = ctl.eval(&xk.ctrl, &input, &hold).map_err(|e| SimError {
                    t_s: tk,
                    kind: e.into(),
                })?;
                Ok(self.derivative(&xk, ex, &e.command, e.derivative))
            };
            let res = (|| {
                let k2 = stage(t + 0.5 * h, &ex_half, x.add_scaled(0.5 * h, &k1))?;
                let k3 = stage(t + 0.5 * h, &ex_half, x.add_scaled(0.5 * h, &k2))?;
                let k4 = stage(t_next, &ex1, x.add_scaled(h, &k3))?;
                Ok::<_, SimError>(rk4_combine(&x, h, [&k1, &k2, &k3, &k4]))
            })();
            let mut xn = match res {
                Ok(v) => v,
                Err(e) => return fail(e.t_s, e.kind, k),
            };
            if !xn.plant.is_finite() || !xn.q_d.to_array().iter().all(|v| v.is_finite()) {
                return fail(t_next, SimErrorKind::NonFiniteState, k + 1);
            }
            for (which, q) in [(Which::Q, &mut xn.plant.q), (Which::Qd, &mut xn.q_d)] {
                let nrm = q.norm();
                let drift = (nrm - 1.0).abs();
                if drift > self.step.norm_drift_tol {
                    return fail(
                        t_next,
                        SimErrorKind::NormDrift {
                            which,
                            drift,
                            tol: self.step.norm_drift_tol,
                        },
                        k + 1,
                    );
                }
                *q = q.scale(1.0 / nrm);
            }
            x = xn;
            ex0 = ex1;
        }
        RunOutcome {
            steps: n,
            t_end_s: n as f64 * h,
            error: None,
            integrate_seconds: start.elapsed().as_secs_f64(),
        }
    }
}
