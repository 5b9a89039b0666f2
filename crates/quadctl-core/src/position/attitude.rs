//! The attitude laws inside the position loop: each law's lane kernel ([`AttitudeKernel`]: its
//! input from what it senses and the flat map's target) and its scalar law ([`AttitudeLaw`]).

use super::AttitudeTarget;
use crate::controller::{KernelLaw, LaneLaw};
use crate::ofb::{OfbInput, OutputMeasurement, TrackingReference, Xian2015Params};
use crate::quat::Quat;
use crate::scalar::{Lane, Real};

/// An attitude law's lane kernel as the position loop drives it: how to build its input from
/// what it senses and the target. Its altitude term, if it has one, is given `z_d = z` (and
/// `ż_d = ż`), so it rests; its thrust is replaced by the position loop's.
pub trait AttitudeKernel<S: Lane>: LaneLaw<S> + Copy + core::fmt::Debug + PartialEq {
    /// What the law measures of the vehicle (the paper's law: `q` and `z`; a full-state law `q`,
    /// `ω`, `z`, `ż`).
    type Sensed: Copy;
    /// The measured attitude `q`.
    fn attitude(sensed: &Self::Sensed) -> Quat<S>;
    /// The law's input for the target.
    fn input(sensed: &Self::Sensed, target: &AttitudeTarget<S>) -> Self::Input;
}

/// An attitude law the position loop can drive: a [`KernelLaw`] whose kernel is an
/// [`AttitudeKernel`] and whose diagnostics are its kernel's.
pub trait AttitudeLaw<T: Real>:
    KernelLaw<T, Kernel: AttitudeKernel<T, Sensed = Self::Sensed> + LaneLaw<T, Diag = Self::Diag>>
    + Copy
{
    /// What the law measures of the vehicle.
    type Sensed: crate::measurement::Sensed<T>;

    /// The law without its guard on the tilt factor `cos θ cos φ` of its own thrust (67): inside
    /// the position loop that thrust is replaced by the loop's `u = F·b3`, which has no
    /// `1/(cos θ cos φ)`; the loop guards the measured tilt itself (`guard_body_tilt_margin_deg`).
    /// What remains of the guard is `cos θ cos φ ≥ 0`, which the loop's stricter guard implies.
    #[must_use]
    fn without_thrust_guard(self) -> Self;
}

impl<S: Lane> AttitudeKernel<S> for Xian2015Params<S> {
    type Sensed = OutputMeasurement<S>;
    #[inline(always)]
    fn attitude(s: &OutputMeasurement<S>) -> Quat<S> {
        s.q
    }
    #[inline(always)]
    fn input(s: &OutputMeasurement<S>, t: &AttitudeTarget<S>) -> OfbInput<S> {
        OfbInput {
            meas: *s,
            reference: TrackingReference {
                q_d: t.q_d,
                omega_d_rad_s: t.omega_d_rad_s,
                omega_d_dot_rad_s2: t.omega_d_dot_rad_s2,
                z_d_m: s.z_m,
            },
        }
    }
}

impl<T: Real> AttitudeLaw<T> for crate::ofb::Xian2015Ofb<T> {
    type Sensed = OutputMeasurement<T>;
    fn without_thrust_guard(mut self) -> Self {
        self.params_mut().guards.tilt_min = T::zero();
        self
    }
}

/// [`AttitudeKernel`] and [`AttitudeLaw`] for full-state laws (`Input = FullStateInput`), invoked
/// by the registry for each (the law type, its params type, the kernel).
macro_rules! full_state_attitude_law {
    ($law:ident, $params:ident) => {
        impl<S: $crate::scalar::Lane> $crate::position::AttitudeKernel<S> for $params<S> {
            type Sensed = $crate::measurement::FullStateMeasurement<S>;
            #[inline(always)]
            fn attitude(s: &Self::Sensed) -> $crate::quat::Quat<S> {
                s.q
            }
            #[inline(always)]
            fn input(
                s: &Self::Sensed,
                t: &$crate::position::AttitudeTarget<S>,
            ) -> $crate::full_state::FullStateInput<S> {
                $crate::full_state::FullStateInput {
                    meas: *s,
                    reference: $crate::full_state::FullReference {
                        q_d: t.q_d,
                        omega_d_rad_s: t.omega_d_rad_s,
                        omega_d_dot_rad_s2: t.omega_d_dot_rad_s2,
                        z_d_m: s.z_m,
                        zdot_d_m_s: s.zdot_m_s,
                        zddot_d_m_s2: S::zero(),
                    },
                }
            }
        }

        impl<T: $crate::scalar::Real> $crate::position::AttitudeLaw<T> for $law<T> {
            type Sensed = $crate::measurement::FullStateMeasurement<T>;
            fn without_thrust_guard(mut self) -> Self {
                self.params_mut().guard_tilt_min = T::zero();
                self
            }
        }

        /// Every gain per lane: nothing is shared.
        impl<T: $crate::scalar::Real> $crate::batch::Batched<T> for $law<T> {
            type Lanes<S: $crate::scalar::Lane> = $params<S>;
            fn differ(_: &[Self]) -> Option<&'static str> {
                None
            }
            fn gather<S: $crate::scalar::Lane + nalgebra::SimdValue<Element = T>>(
                laws: &[Self],
            ) -> $params<S> {
                let p: [$params<T>; $crate::batch::MAX_LANES] =
                    core::array::from_fn(|l| *laws[l.min(laws.len() - 1)].params());
                $params::gather(&p[..S::LANES])
            }
        }
    };
}
pub(crate) use full_state_attitude_law;
