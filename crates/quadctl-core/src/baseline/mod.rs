//! Baseline controllers for fair comparison. Unlike the paper's output-feedback law
//! they are **full state**: their input type carries the body rate ω and the vertical speed ż,
//! so a reader of a comparison always knows who measured what.
//!
//! * [`pd`] — quaternion-error PD on (e_v, ω̃) with gyroscopic compensation, plus
//!   altitude PD with gravity feed-forward (the classic first try).
//! * [`geometric`] — the SO(3) tracking controller of Lee, Leok & McClamroch (2010),
//!   mapped to this paper's frame conventions.
//! * [`rise`] — a continuous RISE law (robust integral of the sign of the error).
//!
//! Each law is written once over the lane scalar ([`Lane`]), as the paper's law is: its params
//! type is a [`LaneLaw`](crate::controller::LaneLaw) with its guards as masks (measurement and
//! reference finite, then RISE's `|e0|` guard, then the tilt guard of (67), in the scalar
//! order). Its validated law type is a [`KernelLaw`](crate::controller::KernelLaw), whose scalar
//! [`crate::Controller`] runs the kernel at width 1; [`crate::batch::tick_lanes`] runs it at
//! `F64x4`/`F32x8`, one run per lane; `gather` (from `params_type!`) builds the lane parameters
//! from per-run ones.

pub mod geometric;
pub mod pd;
pub mod placed;
pub mod px4;
pub mod rise;
pub mod se3;

use crate::controller::Command;
use crate::error::{ControlError, ParamError, check_tilt};
pub(crate) use crate::error::{positive, positive3};
use crate::quat::Quat;
use crate::scalar::{Lane, Mask, Real, finite, lane};

pub use crate::full_state::{FullReference, FullStateInput, InputChecks};
pub use crate::measurement::FullStateMeasurement;

/// Per lane: the tilt guard of (67) passes (`check_tilt`: `tilt` finite and not below `tilt_min`).
#[inline(always)]
pub fn tilt_ok<S: Lane>(tilt: S, tilt_min: S) -> Mask<S> {
    finite(tilt) & !tilt.simd_lt(tilt_min)
}

/// The tilt guard's error of lane `l`.
#[inline]
pub fn tilt_error<S: Lane>(tilt: S, tilt_min: S, l: usize) -> Option<ControlError> {
    check_tilt(lane(tilt, l), lane(tilt_min, l)).err()
}

/// The input-only terms of a stateless baseline: its whole evaluation (the command does not
/// depend on a state), with the terms its input guards test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StatelessPrepared<T> {
    /// The command, evaluated from the input alone.
    pub command: Command<T>,
    /// Its diagnostics.
    pub diag: BaselineDiag<T>,
    /// The finiteness terms of the input guards.
    pub checks: InputChecks<T>,
}

/// A stateless full-state law over the lane scalar: the command is a function of the current
/// input alone. The crate's `stateless_law!` macro makes it a [`LaneLaw`](crate::controller::LaneLaw) (its
/// whole evaluation is its prepared term) and its controller type a [`crate::Controller`].
pub trait StatelessLaw<S: Lane> {
    /// The tilt guard of (67) (the law's only guard besides finiteness).
    fn tilt_min(&self) -> S;
    /// Command and diagnostics, every guard aside.
    fn law(&self, input: &FullStateInput<S>) -> (Command<S>, BaselineDiag<S>);

    /// [`LaneLaw::prepare`](crate::controller::LaneLaw::prepare) of the law: its evaluation and
    /// the lanes whose input guards pass (measurement, reference finite; tilt).
    #[inline(always)]
    fn prepare_stateless(&self, input: &FullStateInput<S>) -> (StatelessPrepared<S>, Mask<S>) {
        let checks = input.checks();
        let (command, diag) = self.law(input);
        let ok = checks.ok() & tilt_ok(diag.tilt, self.tilt_min());
        (
            StatelessPrepared {
                command,
                diag,
                checks,
            },
            ok,
        )
    }

    /// The first failed input guard of lane `l`, in the scalar order: measurement finite,
    /// reference finite, tilt.
    #[inline]
    fn prepare_error_stateless(
        &self,
        pre: &StatelessPrepared<S>,
        l: usize,
    ) -> Option<ControlError> {
        pre.checks
            .lane_error(l)
            .or_else(|| tilt_error(pre.diag.tilt, self.tilt_min(), l))
    }
}

/// The [`LaneLaw`](crate::controller::LaneLaw) of a [`StatelessLaw`] params type and the
/// [`KernelLaw`](crate::controller::KernelLaw) of its validated law type (whose
/// [`crate::Controller`] is the kernel at width 1). A macro, not a blanket impl: a blanket impl
/// would conflict with the stateful laws' own impls.
macro_rules! stateless_law {
    ($params:ident, $law:ident) => {
        impl<S: $crate::scalar::Lane> $crate::controller::LaneLaw<S> for $params<S> {
            type Input = $crate::baseline::FullStateInput<S>;
            type State = $crate::ode::Stateless;
            type Hold = ();
            type Diag = $crate::baseline::BaselineDiag<S>;
            type Prepared = $crate::baseline::StatelessPrepared<S>;

            #[inline(always)]
            fn prepare(&self, input: &Self::Input) -> (Self::Prepared, $crate::scalar::Mask<S>) {
                $crate::baseline::StatelessLaw::prepare_stateless(self, input)
            }

            #[inline]
            fn prepare_error(
                &self,
                pre: &Self::Prepared,
                l: usize,
            ) -> Option<$crate::error::ControlError> {
                $crate::baseline::StatelessLaw::prepare_error_stateless(self, pre, l)
            }

            #[inline(always)]
            fn hold(&self, _: &Self::State, _: &Self::Prepared) {}

            /// The prepared evaluation (stateless: the state sum is zero, `d` stays as it is).
            #[inline(always)]
            fn stage(
                &self,
                _: &Self::State,
                pre: &Self::Prepared,
                _: &(),
                _: &mut Self::State,
            ) -> $crate::controller::LaneStage<S, Self::Diag> {
                $crate::controller::LaneStage {
                    command: pre.command,
                    diag: pre.diag,
                    state_sum: S::zero(),
                }
            }
        }

        impl<T: $crate::scalar::Real> $crate::controller::KernelLaw<T> for $law<T> {
            type Kernel = $params<T>;
            type Diag = $crate::baseline::BaselineDiag<T>;

            fn kernel(&self) -> &$params<T> {
                &self.params
            }

            fn diag(d: &Self::Diag) -> Self::Diag {
                *d
            }

            /// Stateless, once the input guards and the command's checks pass.
            fn initial(
                &self,
                input: &$crate::baseline::FullStateInput<T>,
            ) -> Result<$crate::ode::Stateless, $crate::error::ControlError> {
                let pre = $crate::controller::prepare_scalar(&self.params, input)?;
                $crate::controller::eval_scalar(&self.params, &$crate::ode::Stateless, &pre, &())
                    .map(|_| $crate::ode::Stateless)
            }
        }
    };
}
pub(crate) use stateless_law;

crate::fields::lane_struct! {
    signal;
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
}

crate::defaults::params_type! {
    /// Altitude PD with feed-forward of gravity and of the reference acceleration, divided by the
    /// tilt factor so that the vertical component of the thrust is the PD's force:
    /// `u = (m̂(g + z̈_d) + k_p e_z + k_d ė_z) / (cosθcosφ)`. This is *not* Lee et al.'s thrust law
    /// `f = −(−k_x e_x − k_v e_v − m g e3 + m ẍ_d)·R e3`, which projects the desired force onto the
    /// body z axis (multiplies by cosθcosφ for the z part); the two agree to first order in the
    /// tilt, and differ by a factor (cosθcosφ)² in the vertical force delivered when tilted.
    pub struct AltitudePd<T> {
        /// `k_p` (N/m).
        pub kp_n_per_m: T,
        /// `k_d` (N·s/m).
        pub kd_n_s_per_m: T,
        /// `m̂` (kg).
        pub mass_estimate_kg: T,
        /// Nominal g (m/s²) of the feed-forward. Default (and not written when equal):
        /// [`NOMINAL_G_M_S2`](crate::defaults::NOMINAL_G_M_S2).
        #[serde(default = "crate::defaults::nominal_g", skip_serializing_if = "crate::defaults::is_nominal_g")]
        pub gravity_m_s2: T,
    }
}

impl<T: Real> AltitudePd<T> {
    /// Gains and `m̂` positive and finite (the error names the field).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("altitude.kp_n_per_m", self.kp_n_per_m)?;
        positive("altitude.kd_n_s_per_m", self.kd_n_s_per_m)?;
        positive("altitude.mass_estimate_kg", self.mass_estimate_kg)?;
        positive("altitude.gravity_m_s2", self.gravity_m_s2)
    }

    /// The gains on a vehicle `r` times as heavy (the similarity rule of `docs/vehicles.md`:
    /// force-like gains and `m̂` times `r`; `g` is physical).
    pub fn scale_gains(&mut self, r: T) {
        self.kp_n_per_m *= r;
        self.kd_n_s_per_m *= r;
        self.mass_estimate_kg *= r;
    }
}

impl<S: Lane> AltitudePd<S> {
    /// `(u, u_eq, tilt)` without the tilt guard (see [`tilt_ok`]).
    #[inline(always)]
    pub fn thrust_unguarded(&self, input: &FullStateInput<S>) -> (S, S, S) {
        let (m, r) = (&input.meas, &input.reference);
        let tilt = m.q.tilt_factor();
        let u_eq = self.mass_estimate_kg * (self.gravity_m_s2 + r.zddot_d_m_s2)
            + self.kp_n_per_m * (r.z_d_m - m.z_m)
            + self.kd_n_s_per_m * (r.zdot_d_m_s - m.zdot_m_s);
        (u_eq / tilt, u_eq, tilt)
    }
}

/// What a stateless baseline's parameters share: `validate` (each per-axis gain positive, the
/// altitude loop, the tilt guard in (0, 1); the error names the config key) and `scale_gains`,
/// and its law's validating constructor `new` and `params` (`cast` and `gather` come with
/// `params_type!`).
macro_rules! axis_gains_params {
    ($t:ident, $law:ident { $($v:ident),+ $(,)? }) => {
        impl<T: $crate::scalar::Real> $t<T> {
            /// Checks every field; the error names the first bad one by its config key.
            pub fn validate(&self) -> Result<(), $crate::error::ParamError> {
                $($crate::baseline::positive3(
                    [
                        concat!(stringify!($v), "[0]"),
                        concat!(stringify!($v), "[1]"),
                        concat!(stringify!($v), "[2]"),
                    ],
                    &self.$v,
                )?;)+
                self.altitude.validate()?;
                $crate::error::open_unit("guard_tilt_min", self.guard_tilt_min)
            }

            /// The gains on a vehicle whose inertia is `s` times (per axis) and mass `r` times
            /// this one's, by the similarity rule (`docs/vehicles.md`): the torque-like gains
            /// and `Ĵ` times `s`, the altitude loop's times `r` (for a pole placement, the
            /// placement on the new vehicle: `K ∝ J`, `k ∝ m`).
            pub fn scale_gains(&mut self, s: &nalgebra::Vector3<T>, r: T) {
                $(self.$v.component_mul_assign(s);)+
                self.altitude.scale_gains(r);
            }
        }

        impl<T: $crate::scalar::Real> $law<T> {
            /// The law, its parameters validated (`validate`).
            pub fn new(params: $t<T>) -> Result<Self, $crate::error::ParamError> {
                params.validate()?;
                Ok(Self { params })
            }

            /// The validated parameters.
            pub fn params(&self) -> &$t<T> {
                &self.params
            }

            /// The parameters, for a caller in this crate that keeps them valid.
            pub(crate) fn params_mut(&mut self) -> &mut $t<T> {
                &mut self.params
            }
        }
    };
}
pub(crate) use axis_gains_params;
