//! A continuous RISE law (robust integral of the sign of the error; Xian, Dawson, de Queiroz &
//! Chen, IEEE TAC 2004), the continuous relative of the paper's sgn terms, on full state.
//!
//! Attitude, with `e1 = e_v`, `ė1 = ½ B_ev ω̃` ((14), from the measured ω) and `e2 = ė1 + α1 e1`:
//! `τ_eq = −[(k_s + 1)(e2 − e2(0)) + ν]`, `ν̇ = (k_s + 1) α2 e2 + β sgn(e2)`, `τ = 2 B_evᵀ τ_eq` (23).
//! Altitude, with `e1 = e_z = z_d − z`, `e2 = ė_z + α1z e_z`:
//! `u_eq = m̂ g + (k_sz + 1)(e2 − e2(0)) + ν_z`, `ν̇_z = (k_sz + 1) α2z e2 + β_z sgn(e2)`,
//! `u = u_eq/(cosθcosφ)`. The sgn enters only through an integral: the command is continuous.

//!
//! The law is written once over the lane scalar ([`Lane`]): [`RiseParams`] is its [`LaneLaw`],
//! run by the scalar [`RiseFullState`] at width 1 and by [`crate::batch::tick_lanes`] at
//! `F64x4`/`F32x8`.

use nalgebra::Vector3;

use super::{BaselineDiag, FullStateInput, InputChecks, positive, positive3, tilt_ok};
use crate::controller::{Command, KernelLaw, LaneLaw, LaneStage, RunnerGuards, prepare_scalar};
use crate::error::{AttitudeSingularity, ControlError, ParamError, open_unit};
use crate::quat::{Quat, angular_velocity_error, attitude_error, b_v};
use crate::scalar::{Lane, Mask, Real, c, lane, sgn, to_f64};

crate::defaults::params_type! {
    /// Gains of one RISE loop.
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
}

crate::defaults::params_type! {
    /// Parameters of [`RiseFullState`].
    pub struct RiseParams<T> {
        /// Gains of the attitude loop (on `e1 = e_v`).
        pub attitude: RiseGains<T>,
        /// Gains of the altitude loop (on `e1 = e_z = z_d − z`).
        pub altitude: RiseGains<T>,
        /// `m̂` of the gravity feed-forward (kg).
        pub mass_estimate_kg: T,
        /// Nominal g (m/s²). Default (and not written when equal):
        /// [`NOMINAL_G_M_S2`](crate::defaults::NOMINAL_G_M_S2).
        #[serde(default = "crate::defaults::nominal_g", skip_serializing_if = "crate::defaults::is_nominal_g")]
        pub gravity_m_s2: T,
        /// Smallest `|e0|` accepted (`B_ev` is singular at e0 = 0). Default 1e-2.
        #[serde(default = "crate::defaults::default_e0_min")]
        pub guard_e0_min: T,
        /// Smallest `cos θ cos φ` accepted by the thrust of (67). Default 0.1.
        #[serde(default = "crate::defaults::default_tilt_min")]
        pub guard_tilt_min: T,
        /// `S` of the similarity rule (`docs/vehicles.md`): the torque is `S · 2B_eᵀτ_eq`. The
        /// law's `k_s + 1` has a unit term, so gains placed on one vehicle move to another by
        /// this output scale. Default (and not written when) 1.
        #[serde(default = "crate::defaults::ones3", skip_serializing_if = "crate::defaults::is_ones3")]
        pub torque_scale: Vector3<T>,
        /// `r` of the same rule: the altitude feedback is scaled by `r`, the feed-forward `m̂g`
        /// is not. Default 1.
        #[serde(default = "crate::defaults::one", skip_serializing_if = "crate::defaults::is_one")]
        pub force_scale: T,
    }
}

crate::fields::lane_struct! {
    state;
    /// State: the integrals ν, ν_z and the initial `e2(0)`, `e2z(0)` (constant).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct RiseState<T> {
        /// `ν` of the attitude loop, the integral of `(k_s + 1) α2 e2 + β sgn(e2)`.
        pub nu: Vector3<T>,
        /// `ν_z` of the altitude loop (N, added to `u_eq`), the integral of `(k_sz + 1) α2z e2z + β_z sgn(e2z)`.
        pub nu_z: T,
        /// `e2(0)` of the attitude loop (constant: its derivative is zero).
        pub e2_0: Vector3<T>,
        /// `e2z(0)` of the altitude loop (m/s; constant).
        pub e2z_0: T,
    }
}

impl<S: Lane> RiseState<S> {
    /// All components zero.
    pub fn zeros() -> Self {
        Self {
            nu: Vector3::zeros(),
            nu_z: S::zero(),
            e2_0: Vector3::zeros(),
            e2z_0: S::zero(),
        }
    }

    /// The sum of all components (finite when every component is, short of overflow).
    #[inline(always)]
    fn finiteness_sum(&self) -> S {
        self.nu.x
            + self.nu.y
            + self.nu.z
            + self.nu_z
            + self.e2_0.x
            + self.e2_0.y
            + self.e2_0.z
            + self.e2z_0
    }
}

crate::fields::lane_struct! {
    signal;
    /// `sgn(e2)` of both loops, held over an integration step.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct RiseHold<T> {
        /// `sgn(e2)` of the attitude loop, per axis.
        pub attitude: Vector3<T>,
        /// `sgn(e2z)` of the altitude loop.
        pub altitude: T,
    }
}

/// Input-only terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RisePrepared<T> {
    e_q: Quat<T>,
    e2: Vector3<T>,
    e_z: T,
    e2z: T,
    tilt: T,
    checks: InputChecks<T>,
}

impl<S: Lane> RisePrepared<S> {
    /// `e_q` of (8).
    #[inline]
    pub fn e_q(&self) -> &Quat<S> {
        &self.e_q
    }

    /// `e2 = ė1 + α1 e1` of the attitude loop.
    #[inline]
    pub fn e2(&self) -> &Vector3<S> {
        &self.e2
    }

    /// `e2z = ė_z + α1z e_z` of the altitude loop.
    #[inline]
    pub fn e2z(&self) -> S {
        self.e2z
    }

    /// `cos θ cos φ` of (67).
    #[inline]
    pub fn tilt(&self) -> S {
        self.tilt
    }
}

/// The RISE law (full state).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiseFullState<T> {
    params: RiseParams<T>,
}

impl<T: Real> RiseFullState<T> {
    /// The law with validated gains (the error names the first bad field).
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
        positive3(
            ["torque_scale[0]", "torque_scale[1]", "torque_scale[2]"],
            &params.torque_scale,
        )?;
        positive("force_scale", params.force_scale)?;
        open_unit("guard_e0_min", params.guard_e0_min)?;
        open_unit("guard_tilt_min", params.guard_tilt_min)?;
        Ok(Self { params })
    }

    /// The validated parameters.
    pub fn params(&self) -> &RiseParams<T> {
        &self.params
    }

    /// The parameters, for a caller in this crate that keeps them valid.
    pub(crate) fn params_mut(&mut self) -> &mut RiseParams<T> {
        &mut self.params
    }
}

impl<T: Real> RiseParams<T> {
    /// The law on a vehicle whose inertia is `s` times (per axis) and mass `r` times this one's,
    /// by the similarity rule (`docs/vehicles.md`): the torque scale times `s`, the force scale
    /// and `m̂` times `r` (the error dynamics, in units of the reference vehicle, unchanged).
    pub fn scale_gains(&mut self, s: &Vector3<T>, r: T) {
        self.torque_scale.component_mul_assign(s);
        self.force_scale *= r;
        self.mass_estimate_kg *= r;
    }
}

impl<S: Lane> RiseParams<S> {
    /// The state at t = 0 from the first prepared input: `ν = 0`, `e2(0)`, `e2z(0)`.
    #[inline]
    pub fn initial_state(&self, pre: &RisePrepared<S>) -> RiseState<S> {
        RiseState {
            nu: Vector3::zeros(),
            nu_z: S::zero(),
            e2_0: pre.e2,
            e2z_0: pre.e2z,
        }
    }
}

/// The RISE law over the lane scalar: the scalar [`RiseFullState`] runs it at width 1, the
/// lock-step [`crate::batch::tick_lanes`] at `F64x4`/`F32x8`.
impl<S: Lane> LaneLaw<S> for RiseParams<S> {
    type Input = FullStateInput<S>;
    type State = RiseState<S>;
    type Hold = RiseHold<S>;
    type Diag = BaselineDiag<S>;
    type Prepared = RisePrepared<S>;

    /// The input terms and their guards: measurement and reference finite, `|e0| ≥ e0_min`
    /// (`B_ev` of (14) is singular at e0 = 0), the tilt guard of (67).
    #[inline(always)]
    fn prepare(&self, input: &FullStateInput<S>) -> (RisePrepared<S>, Mask<S>) {
        let p = self;
        let checks = input.checks();
        let (m, r) = (&input.meas, &input.reference);
        let e_q = attitude_error(&m.q, &r.q_d);
        let tilt = m.q.tilt_factor();
        let w_t = angular_velocity_error(&m.omega_rad_s, &e_q, &r.omega_d_rad_s);
        let e1_dot = b_v(&e_q) * w_t * c::<S>(0.5); // (14)
        let e_z = r.z_d_m - m.z_m;
        let e_z_dot = r.zdot_d_m_s - m.zdot_m_s;
        let ok = checks.ok()
            & !e_q.w.simd_abs().simd_lt(p.guard_e0_min)
            & tilt_ok(tilt, p.guard_tilt_min);
        let pre = RisePrepared {
            e_q,
            e2: e1_dot + e_q.v * p.attitude.alpha1,
            e_z,
            e2z: e_z_dot + e_z * p.altitude.alpha1,
            tilt,
            checks,
        };
        (pre, ok)
    }

    /// The first failed input guard of lane `l`, in the scalar order: measurement finite,
    /// reference finite, the `e0` guard, the tilt guard.
    #[inline]
    fn prepare_error(&self, pre: &RisePrepared<S>, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        if let Some(e) = pre.checks.lane_error(l) {
            return Some(e);
        }
        let (e0, e0_min) = (lane(pre.e_q.w, l), lane(self.guard_e0_min, l));
        if e0.abs() < e0_min {
            return Some(ControlError::AttitudeBarrier {
                e0: to_f64(e0),
                guard: to_f64(e0_min),
                at: AttitudeSingularity::Jacobian,
            });
        }
        super::tilt_error(pre.tilt, self.guard_tilt_min, l)
    }

    #[inline(always)]
    fn hold(&self, _: &RiseState<S>, pre: &RisePrepared<S>) -> RiseHold<S> {
        RiseHold {
            attitude: pre.e2.map(sgn),
            altitude: sgn(pre.e2z),
        }
    }

    #[inline(always)]
    fn stage(
        &self,
        x: &RiseState<S>,
        pre: &RisePrepared<S>,
        hold: &RiseHold<S>,
        d: &mut RiseState<S>,
    ) -> LaneStage<S, BaselineDiag<S>> {
        let p = self;
        let (a, z) = (&p.attitude, &p.altitude);
        let ks1 = a.ks + S::one();
        let tau_eq = -((pre.e2 - x.e2_0) * ks1 + x.nu);
        let (e0, e_v) = (pre.e_q.w, pre.e_q.v);
        // (23), times the similarity scale (1: the same bits).
        let torque =
            ((tau_eq * e0 - e_v.cross(&tau_eq)) * c::<S>(2.0)).component_mul(&p.torque_scale);
        let ksz1 = z.ks + S::one();
        let r = p.force_scale;
        let u_eq =
            p.mass_estimate_kg * p.gravity_m_s2 + ksz1 * (pre.e2z - x.e2z_0) * r + x.nu_z * r;
        let thrust = u_eq / pre.tilt;
        *d = RiseState {
            nu: pre.e2 * (ks1 * a.alpha2) + hold.attitude * a.beta,
            nu_z: ksz1 * z.alpha2 * pre.e2z + z.beta * hold.altitude,
            e2_0: Vector3::zeros(),
            e2z_0: S::zero(),
        };
        LaneStage {
            command: Command {
                thrust_n: thrust,
                torque_nm: torque,
            },
            diag: BaselineDiag {
                e_q: pre.e_q,
                e_z_m: pre.e_z,
                u_eq_n: u_eq,
                tilt: pre.tilt,
            },
            state_sum: x.finiteness_sum(),
        }
    }
}

impl<T: Real> KernelLaw<T> for RiseFullState<T> {
    type Kernel = RiseParams<T>;
    type Diag = BaselineDiag<T>;

    fn kernel(&self) -> &RiseParams<T> {
        &self.params
    }

    fn diag(d: &BaselineDiag<T>) -> BaselineDiag<T> {
        *d
    }

    /// `e1 = e_v` moves through `B_ev` of (14), singular at e0 = 0: a step (or a sampled tick)
    /// that carries e0 across zero without landing in the `|e0| < e0_min` band has crossed that
    /// singularity, and the integral ν built on one side pushes the wrong way on the other.
    fn declared_guards(&self) -> RunnerGuards {
        RunnerGuards {
            e0_sign_flip: Some(AttitudeSingularity::Jacobian),
        }
    }

    fn initial(&self, input: &FullStateInput<T>) -> Result<RiseState<T>, ControlError> {
        let pre = prepare_scalar(&self.params, input)?;
        Ok(self.params.initial_state(&pre))
    }
}
