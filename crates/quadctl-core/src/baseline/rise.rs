//! A continuous RISE law (robust integral of the sign of the error; Xian, Dawson, de Queiroz &
//! Chen, IEEE TAC 2004), the continuous relative of the paper's sgn terms, on full state.
//!
//! Attitude, with `e1 = e_v`, `ė1 = ½ B_ev ω̃` ((14), from the measured ω) and `e2 = ė1 + α1 e1`:
//! `τ_eq = −[(k_s + 1)(e2 − e2(0)) + ν]`, `ν̇ = (k_s + 1) α2 e2 + β sgn(e2)`, `τ = 2 B_evᵀ τ_eq` (23).
//! Altitude, with `e1 = e_z = z_d − z`, `e2 = ė_z + α1z e_z`:
//! `u_eq = m̂ g + (k_sz + 1)(e2 − e2(0)) + ν_z`, `ν̇_z = (k_sz + 1) α2z e2 + β_z sgn(e2)`,
//! `u = u_eq/(cosθcosφ)`. The sgn enters only through an integral: the command is continuous.

use nalgebra::Vector3;

use super::{BaselineDiag, FullStateInput, positive, positive3};
use crate::controller::RunnerGuards;
use crate::controller::{Command, Controller, Eval};
use crate::error::{AttitudeSingularity, ControlError, ParamError, Term, check_tilt, open_unit};
use crate::ode::OdeState;
use crate::quat::{Quat, angular_velocity_error, attitude_error, b_v};
use crate::scalar::{Real, c, sgn, to_f64};

/// Gains of one RISE loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseGains<T> {
    /// `k_s`.
    pub ks: T,
    /// `α1` (1/s).
    pub alpha1: T,
    /// `α2` (1/s).
    pub alpha2: T,
    /// `β`: must exceed the bound of the disturbance terms and their derivative.
    pub beta: T,
}

/// Parameters of [`RiseFullState`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseParams<T> {
    pub attitude: RiseGains<T>,
    pub altitude: RiseGains<T>,
    /// `m̂` of the gravity feed-forward (kg).
    pub mass_estimate_kg: T,
    /// Nominal g (m/s²).
    pub gravity_m_s2: T,
    /// Smallest `|e0|` (B_ev singular at e0 = 0) and `cos θ cos φ` accepted.
    pub e0_min: T,
    pub tilt_min: T,
}

/// State: the integrals ν, ν_z and the initial `e2(0)`, `e2z(0)` (constant).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseState<T: Real> {
    pub nu: Vector3<T>,
    pub nu_z: T,
    pub e2_0: Vector3<T>,
    pub e2z_0: T,
}

impl<T: Real> OdeState<T> for RiseState<T> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            nu: self.nu + d.nu * k,
            nu_z: self.nu_z + d.nu_z * k,
            e2_0: self.e2_0 + d.e2_0 * k,
            e2z_0: self.e2z_0 + d.e2z_0 * k,
        }
    }
}

/// `sgn(e2)` of both loops, held over an integration step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseHold<T> {
    pub attitude: Vector3<T>,
    pub altitude: T,
}

/// Input-only terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RisePrepared<T: Real> {
    e_q: Quat<T>,
    e2: Vector3<T>,
    e_z: T,
    e2z: T,
    tilt: T,
}

/// The RISE law (full state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseFullState<T> {
    params: RiseParams<T>,
}

impl<T: Real> RiseFullState<T> {
    pub fn new(params: RiseParams<T>) -> Result<Self, ParamError> {
        for (g, n) in [
            (
                &params.attitude,
                ["attitude.ks", "attitude.alpha1", "attitude.alpha2"],
            ),
            (
                &params.altitude,
                ["altitude.ks", "altitude.alpha1", "altitude.alpha2"],
            ),
        ] {
            positive3(n, &Vector3::new(g.ks, g.alpha1, g.alpha2))?;
        }
        positive("attitude.beta", params.attitude.beta)?;
        positive("altitude.beta", params.altitude.beta)?;
        positive("mass_estimate_kg", params.mass_estimate_kg)?;
        positive("gravity_m_s2", params.gravity_m_s2)?;
        open_unit("e0_min", params.e0_min)?;
        open_unit("tilt_min", params.tilt_min)?;
        Ok(Self { params })
    }
}

impl<T: Real> Controller<T> for RiseFullState<T> {
    type Input = FullStateInput<T>;
    type State = RiseState<T>;
    type Hold = RiseHold<T>;
    type Diag = BaselineDiag<T>;
    type Prepared = RisePrepared<T>;

    /// `e1 = e_v` moves through `B_ev` of (14), singular at e0 = 0: a step (or a sampled tick)
    /// that carries e0 across zero without landing in the `|e0| < e0_min` band has crossed that
    /// singularity, and the integral ν built on one side pushes the wrong way on the other.
    fn runner_guards(&self) -> RunnerGuards {
        RunnerGuards {
            e0_sign_flip: Some(AttitudeSingularity::Jacobian),
        }
    }

    fn initial_state(&self, input: &FullStateInput<T>) -> Result<RiseState<T>, ControlError> {
        let pre = self.prepare(input)?;
        Ok(RiseState {
            nu: Vector3::zeros(),
            nu_z: T::zero(),
            e2_0: pre.e2,
            e2z_0: pre.e2z,
        })
    }

    #[inline]
    fn hold(&self, _: &RiseState<T>, pre: &RisePrepared<T>) -> RiseHold<T> {
        RiseHold {
            attitude: pre.e2.map(sgn),
            altitude: sgn(pre.e2z),
        }
    }

    #[inline]
    fn prepare(&self, input: &FullStateInput<T>) -> Result<RisePrepared<T>, ControlError> {
        input.check()?;
        let p = &self.params;
        let (m, r) = (&input.meas, &input.reference);
        let e_q = attitude_error(&m.q, &r.q_d);
        if e_q.w.abs() < p.e0_min {
            return Err(ControlError::AttitudeBarrier {
                e0: to_f64(e_q.w),
                guard: to_f64(p.e0_min),
                at: AttitudeSingularity::Jacobian,
            });
        }
        let tilt = m.q.tilt_factor();
        check_tilt(tilt, p.tilt_min)?;
        let w_t = angular_velocity_error(&m.omega_rad_s, &e_q, &r.omega_d_rad_s);
        let e1_dot = b_v(&e_q) * w_t * c::<T>(0.5); // (14)
        let e_z = r.z_d_m - m.z_m;
        let e_z_dot = r.zdot_d_m_s - m.zdot_m_s;
        Ok(RisePrepared {
            e_q,
            e2: e1_dot + e_q.v * p.attitude.alpha1,
            e_z,
            e2z: e_z_dot + e_z * p.altitude.alpha1,
            tilt,
        })
    }

    #[inline]
    fn eval_prepared(
        &self,
        x: &RiseState<T>,
        pre: &RisePrepared<T>,
        hold: &RiseHold<T>,
    ) -> Result<Eval<T, RiseState<T>, BaselineDiag<T>>, ControlError> {
        let p = &self.params;
        let (a, z) = (&p.attitude, &p.altitude);
        let ks1 = a.ks + T::one();
        let tau_eq = -((pre.e2 - x.e2_0) * ks1 + x.nu);
        let (e0, e_v) = (pre.e_q.w, pre.e_q.v);
        let torque = (tau_eq * e0 - e_v.cross(&tau_eq)) * c::<T>(2.0); // (23)
        let ksz1 = z.ks + T::one();
        let u_eq = p.mass_estimate_kg * p.gravity_m_s2 + ksz1 * (pre.e2z - x.e2z_0) + x.nu_z;
        let thrust = u_eq / pre.tilt;
        if !(torque.iter().all(|v| v.is_finite()) && thrust.is_finite()) {
            return Err(ControlError::NonFinite {
                term: if thrust.is_finite() {
                    Term::Torque
                } else {
                    Term::Thrust
                },
            });
        }
        Ok(Eval {
            command: Command {
                thrust_n: thrust,
                torque_nm: torque,
            },
            derivative: RiseState {
                nu: pre.e2 * (ks1 * a.alpha2) + hold.attitude * a.beta,
                nu_z: ksz1 * z.alpha2 * pre.e2z + z.beta * hold.altitude,
                e2_0: Vector3::zeros(),
                e2z_0: T::zero(),
            },
            diag: BaselineDiag {
                e_q: pre.e_q,
                e_z_m: pre.e_z,
                u_eq_n: u_eq,
                tilt: pre.tilt,
            },
        })
    }
}
