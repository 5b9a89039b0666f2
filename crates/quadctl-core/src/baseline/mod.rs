//! Baseline controllers for fair comparison (issue #4). Unlike the paper's output-feedback law
//! they are **full state**: their input type carries the body rate ω and the vertical speed ż,
//! so a reader of a comparison always knows who measured what.
//!
//! * [`pd::PdFullState`] — quaternion-error PD on (e_v, ω̃) with gyroscopic compensation, plus
//!   altitude PD with gravity feed-forward (the classic first try).
//! * [`geometric::GeometricSo3`] — the SO(3) tracking controller of Lee, Leok & McClamroch (2010),
//!   mapped to this paper's frame conventions.
//! * [`rise::RiseFullState`] — a continuous RISE law (robust integral of the sign of the error).

pub mod geometric;
pub mod pd;
pub mod rise;

use nalgebra::Vector3;

use crate::controller::Eval;
use crate::error::{ControlError, ParamError, Term, check_tilt, open_unit};
use crate::ode::Stateless;
use crate::quat::Quat;
use crate::scalar::{Real, to_f64};

/// A full-state measurement: attitude, body rate, altitude and vertical speed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullStateMeasurement<T> {
    pub q: Quat<T>,
    /// Body angular velocity ω (rad/s).
    pub omega_rad_s: Vector3<T>,
    pub z_m: T,
    pub zdot_m_s: T,
}

/// The reference a full-state law tracks: attitude and its rates, altitude and its derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullReference<T> {
    pub q_d: Quat<T>,
    pub omega_d_rad_s: Vector3<T>,
    pub omega_d_dot_rad_s2: Vector3<T>,
    pub z_d_m: T,
    pub zdot_d_m_s: T,
    pub zddot_d_m_s2: T,
}

impl<T: Copy> FullReference<T> {
    /// The part an output-feedback law tracks (`q_d`, its rates and `z_d`).
    #[inline]
    pub fn tracking(&self) -> crate::ofb::TrackingReference<T> {
        crate::ofb::TrackingReference {
            q_d: self.q_d,
            omega_d_rad_s: self.omega_d_rad_s,
            omega_d_dot_rad_s2: self.omega_d_dot_rad_s2,
            z_d_m: self.z_d_m,
        }
    }
}

/// Input of a full-state law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullStateInput<T> {
    pub meas: FullStateMeasurement<T>,
    pub reference: FullReference<T>,
}

impl<T: Real> FullStateInput<T> {
    pub(crate) fn check(&self) -> Result<(), ControlError> {
        let m = &self.meas;
        let ok =
            m.q.to_array()
                .iter()
                .chain(m.omega_rad_s.iter())
                .all(|v| v.is_finite())
                && m.z_m.is_finite()
                && m.zdot_m_s.is_finite();
        if !ok {
            return Err(ControlError::NonFinite {
                term: Term::Measurement,
            });
        }
        let r = &self.reference;
        let ok = r
            .q_d
            .to_array()
            .iter()
            .chain(r.omega_d_rad_s.iter())
            .chain(r.omega_d_dot_rad_s2.iter())
            .all(|v| v.is_finite())
            && r.z_d_m.is_finite()
            && r.zdot_d_m_s.is_finite()
            && r.zddot_d_m_s2.is_finite();
        if ok {
            Ok(())
        } else {
            Err(ControlError::NonFinite {
                term: Term::Reference,
            })
        }
    }
}

/// A stateless full-state law: the command is a function of the current input alone. Such a law
/// is a [`crate::Controller`] through [`crate::ode::Stateless`]:
/// its whole evaluation is its prepared term.
pub trait StatelessLaw<T: Real> {
    fn law(
        &self,
        input: &FullStateInput<T>,
    ) -> Result<Eval<T, Stateless, BaselineDiag<T>>, ControlError>;
}

/// The [`Controller`] of a [`StatelessLaw`]: its whole evaluation is its prepared term. (A macro,
/// not a blanket impl: a blanket impl would conflict with the stateful laws' own impls.)
macro_rules! stateless_controller {
    ($law:ident) => {
        impl<T: Real> $crate::controller::Controller<T> for $law<T> {
            type Input = $crate::baseline::FullStateInput<T>;
            type State = $crate::ode::Stateless;
            type Hold = ();
            type Diag = $crate::baseline::BaselineDiag<T>;
            type Prepared = $crate::controller::Eval<
                T,
                $crate::ode::Stateless,
                $crate::baseline::BaselineDiag<T>,
            >;

            fn initial_state(
                &self,
                input: &Self::Input,
            ) -> Result<Self::State, $crate::error::ControlError> {
                $crate::controller::Controller::prepare(self, input).map(|_| $crate::ode::Stateless)
            }

            fn hold(&self, _: &Self::State, _: &Self::Prepared) {}

            #[inline]
            fn prepare(
                &self,
                input: &Self::Input,
            ) -> Result<Self::Prepared, $crate::error::ControlError> {
                input.check()?;
                $crate::baseline::StatelessLaw::law(self, input)
            }

            #[inline]
            fn eval_prepared(
                &self,
                _: &Self::State,
                pre: &Self::Prepared,
                _: &(),
            ) -> Result<Self::Prepared, $crate::error::ControlError> {
                Ok(*pre)
            }
        }
    };
}
pub(crate) use stateless_controller;

/// Diagnostics shared by the baselines.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaselineDiag<T> {
    /// `e_q` of (8).
    pub e_q: Quat<T>,
    /// `e_z = z_d − z` (m).
    pub e_z_m: T,
    /// The vertical force the law asks for, `u cosθcosφ` (N).
    pub u_eq_n: T,
    /// `cos θ cos φ`.
    pub tilt: T,
}

/// Altitude PD with feed-forward of gravity and of the reference acceleration, divided by the
/// tilt factor so that the vertical component of the thrust is the PD's force:
/// `u = (m̂(g + z̈_d) + k_p e_z + k_d ė_z) / (cosθcosφ)`. This is *not* Lee et al.'s thrust law
/// `f = −(−k_x e_x − k_v e_v − m g e3 + m ẍ_d)·R e3`, which projects the desired force onto the
/// body z axis (multiplies by cosθcosφ for the z part); the two agree to first order in the
/// tilt, and differ by a factor (cosθcosφ)² in the vertical force delivered when tilted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudePd<T> {
    /// `k_p` (N/m).
    pub kp_n_per_m: T,
    /// `k_d` (N·s/m).
    pub kd_n_s_per_m: T,
    /// `m̂` (kg).
    pub mass_estimate_kg: T,
    /// Nominal g (m/s²).
    pub gravity_m_s2: T,
    /// Smallest `cos θ cos φ` accepted.
    pub tilt_min: T,
}

impl<T: Real> AltitudePd<T> {
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("altitude.kp_n_per_m", self.kp_n_per_m)?;
        positive("altitude.kd_n_s_per_m", self.kd_n_s_per_m)?;
        positive("altitude.mass_estimate_kg", self.mass_estimate_kg)?;
        positive("altitude.gravity_m_s2", self.gravity_m_s2)?;
        open_unit("altitude.tilt_min", self.tilt_min)
    }

    /// `(u, u_eq, tilt)`.
    #[inline]
    pub fn thrust(&self, input: &FullStateInput<T>) -> Result<(T, T, T), ControlError> {
        let (m, r) = (&input.meas, &input.reference);
        let tilt = m.q.tilt_factor();
        check_tilt(tilt, self.tilt_min)?;
        let u_eq = self.mass_estimate_kg * (self.gravity_m_s2 + r.zddot_d_m_s2)
            + self.kp_n_per_m * (r.z_d_m - m.z_m)
            + self.kd_n_s_per_m * (r.zdot_d_m_s - m.zdot_m_s);
        Ok((u_eq / tilt, u_eq, tilt))
    }
}

pub(crate) fn positive<T: Real>(field: &'static str, v: T) -> Result<(), ParamError> {
    if v > T::zero() && v.is_finite() {
        Ok(())
    } else {
        Err(ParamError {
            field,
            value: to_f64(v),
            reason: "must be positive and finite",
        })
    }
}

pub(crate) fn positive3<T: Real>(
    fields: [&'static str; 3],
    v: &Vector3<T>,
) -> Result<(), ParamError> {
    (0..3).try_for_each(|i| positive(fields[i], v[i]))
}
