//! A PX4-style cascade (the structure of PX4's `mc_pos_control` and `mc_att_control`), full
//! state, as a baseline for the position loop:
//!
//! * position P → velocity set-point with the reference's velocity as feed-forward,
//!   `v_sp = v_d + K_p (p_d − p)`;
//! * velocity PI → acceleration set-point with the reference's acceleration as feed-forward,
//!   `a_sp = p̈_d + K_v (v_sp − v) + sat_L(I)`, `İ = K_i (v_sp − v)` (anti-windup: the integral
//!   used is clamped to `±L` per axis, and an axis at its clamp pushing outwards at the step's
//!   start is frozen for the step — a discontinuity held per step, as the sign terms are);
//! * thrust vector `F = m̂(a_sp + g e3)`, `u = F·b3`, the attitude set-point from `F` and the yaw
//!   by the flat map ([`crate::position::flat`]) with the reference's jerk and snap as the only
//!   derivatives (PX4 feeds no derivative of the feedback);
//! * attitude P → rate set-point, `ω_sp = −2 K_att sgn(e0) e_v + R̃ ω_d` (PX4's `2 sgn(q_e,0) q_e,v`
//!   with its `q_e = q⁻¹ q_d`, which is this paper's `e_q` of (8) inverted: `q_e,v = −e_v`);
//! * rate P with the reference's rate derivative as feed-forward,
//!   `τ = Ĵ(K_ω(ω_sp − ω) + R̃ ω̇_d)` (PX4 scales by its normalised gains; here the gains are in
//!   1/s and `Ĵ` gives N·m). No gyroscopic compensation, as in PX4.

use nalgebra::Vector3;

use crate::controller::{Command, KernelLaw, LaneLaw, LaneStage, prepare_scalar};
use crate::error::{ControlError, ParamError, Term, positive, positive3};
use crate::full_state::InputChecks;
use crate::position::{
    AttitudeTarget, FlatGuards, FlatMap, ForceJet, attitude_from_force, thrust_axis,
};
use crate::quat::{Quat, attitude_error};
use crate::scalar::{Lane, Mask, Real, c, lane};

use super::se3::Se3Input;

crate::defaults::params_type! {
    /// Gains of [`Px4Cascade`] (PX4's parameter in brackets).
    pub struct Px4Params<T> {
        /// `K_p` per inertial axis (1/s) [`MPC_XY_P`, `MPC_Z_P`].
        pub k_pos_per_s: Vector3<T>,
        /// `K_v` (1/s) [`MPC_XY_VEL_P_ACC`, `MPC_Z_VEL_P_ACC`].
        pub k_vel_per_s: Vector3<T>,
        /// `K_i` (1/s²) [`MPC_XY_VEL_I_ACC`, `MPC_Z_VEL_I_ACC`].
        pub k_vel_int_per_s2: Vector3<T>,
        /// Clamp of each axis's integral (m/s²).
        pub integral_limit_m_s2: T,
        /// `m̂` (kg).
        pub mass_estimate_kg: T,
        /// `g` (m/s²).
        #[serde(default = "crate::defaults::nominal_g")]
        pub gravity_m_s2: T,
        /// `K_att` per body axis (1/s) [`MC_ROLL_P`, `MC_PITCH_P`, `MC_YAW_P`].
        pub k_att_per_s: Vector3<T>,
        /// `K_ω` per body axis (1/s).
        pub k_rate_per_s: Vector3<T>,
        /// `Ĵ` (kg·m²).
        pub inertia_estimate_kg_m2: Vector3<T>,
        /// Smallest `‖F‖` accepted (N).
        pub guard_force_min_n: T,
        /// Largest desired tilt (deg) [`MPC_TILTMAX_AIR` is a limit there; a guard here].
        pub guard_tilt_max_deg: T,
    }
}

impl<T: Real> Px4Params<T> {
    /// The law on a vehicle whose inertia is `s` times (per axis) and mass `r` times this one's,
    /// by the similarity rule (`docs/vehicles.md`): PX4's gains are per unit mass and inertia
    /// (1/s, 1/s²), so only `m̂`, the force guard (times `r`) and `Ĵ` (times `s`) move.
    pub fn scale_gains(&mut self, s: &Vector3<T>, r: T) {
        self.mass_estimate_kg *= r;
        self.guard_force_min_n *= r;
        self.inertia_estimate_kg_m2.component_mul_assign(s);
    }

    /// PX4's default outer-loop gains (`MPC_XY_P` 0.95, `MPC_Z_P` 1, `MPC_XY_VEL_P_ACC` 1.8,
    /// `MPC_Z_VEL_P_ACC` 4, `MPC_XY_VEL_I_ACC` 0.4, `MPC_Z_VEL_I_ACC` 2, `MC_ROLL_P`/`MC_PITCH_P`
    /// 6.5, `MC_YAW_P` 2.8) with rate loops at 5× the attitude gains, for the vehicle `m`, `J`;
    /// integral clamp 3 m/s², guards 0.1 m g and 60°.
    pub fn px4_defaults(mass_kg: T, inertia_kg_m2: Vector3<T>) -> Self {
        let k_att = Vector3::new(c(6.5), c(6.5), c(2.8));
        Self {
            k_pos_per_s: Vector3::new(c(0.95), c(0.95), c(1.0)),
            k_vel_per_s: Vector3::new(c(1.8), c(1.8), c(4.0)),
            k_vel_int_per_s2: Vector3::new(c(0.4), c(0.4), c(2.0)),
            integral_limit_m_s2: c(3.0),
            mass_estimate_kg: mass_kg,
            gravity_m_s2: c(crate::defaults::NOMINAL_G_M_S2),
            k_rate_per_s: k_att * c::<T>(5.0),
            k_att_per_s: k_att,
            inertia_estimate_kg_m2: inertia_kg_m2,
            guard_force_min_n: mass_kg * c(0.981),
            guard_tilt_max_deg: c(60.0),
        }
    }

    /// Checks every gain (the error names the field).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive3(
            ["k_pos_per_s[0]", "k_pos_per_s[1]", "k_pos_per_s[2]"],
            &self.k_pos_per_s,
        )?;
        positive3(
            ["k_vel_per_s[0]", "k_vel_per_s[1]", "k_vel_per_s[2]"],
            &self.k_vel_per_s,
        )?;
        for (i, f) in [
            "k_vel_int_per_s2[0]",
            "k_vel_int_per_s2[1]",
            "k_vel_int_per_s2[2]",
        ]
        .into_iter()
        .enumerate()
        {
            let v = self.k_vel_int_per_s2[i];
            if !(v >= T::zero() && v.is_finite()) {
                return Err(ParamError {
                    field: f,
                    value: crate::scalar::to_f64(v),
                    reason: "must be non-negative and finite",
                });
            }
        }
        positive("integral_limit_m_s2", self.integral_limit_m_s2)?;
        positive("mass_estimate_kg", self.mass_estimate_kg)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive3(
            ["k_att_per_s[0]", "k_att_per_s[1]", "k_att_per_s[2]"],
            &self.k_att_per_s,
        )?;
        positive3(
            ["k_rate_per_s[0]", "k_rate_per_s[1]", "k_rate_per_s[2]"],
            &self.k_rate_per_s,
        )?;
        positive3(
            [
                "inertia_estimate_kg_m2[0]",
                "inertia_estimate_kg_m2[1]",
                "inertia_estimate_kg_m2[2]",
            ],
            &self.inertia_estimate_kg_m2,
        )?;
        FlatGuards::new(self.guard_force_min_n, self.guard_tilt_max_deg).map(|_| ())
    }
}

crate::fields::lane_struct! {
    signal;
    /// Diagnostics of [`Px4Cascade`].
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Px4Diag<T> {
        /// The attitude set-point.
        pub target: AttitudeTarget<T>,
        /// `F` (N, inertial).
        pub force_n: Vector3<T>,
        /// `p_d − p` (m).
        pub e_m: Vector3<T>,
        /// The velocity set-point (m/s).
        pub v_sp_m_s: Vector3<T>,
        /// The rate set-point (rad/s, body).
        pub omega_sp_rad_s: Vector3<T>,
        /// `e_q` of (8) against the set-point.
        pub e_q: Quat<T>,
        /// `cos θ cos φ` of the measured attitude.
        pub tilt: T,
        /// The flat map of the set-point (what its guards read).
        pub map: FlatMap<T>,
    }
}

crate::fields::lane_struct! {
    params;
    /// The lane kernel of [`Px4Cascade`]: its gains and its flat map's guards (one lane per run;
    /// at width 1 the scalar law). Its state is the velocity integral (m/s²).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Px4Kernel<T> {
        /// The gains.
        pub params: Px4Params<T>,
        /// The flat map's guards.
        pub guards: FlatGuards<T>,
    }
}

impl<S: Lane> Px4Kernel<S> {
    /// The velocity set-point `v_sp = v_d + K_p (p_d − p)` and the velocity error `v_sp − v`.
    #[inline(always)]
    fn velocity_error(&self, input: &Se3Input<S>) -> (Vector3<S>, Vector3<S>) {
        let (m, r) = (&input.meas, &input.reference);
        let v_sp = r.v_m_s + self.params.k_pos_per_s.component_mul(&(r.p_m - m.p_m));
        (v_sp, v_sp - m.v_m_s)
    }
}

/// The cascade over the lane scalar (the scalar [`Px4Cascade`] runs it at width 1). Its checks,
/// in order: the input finite (prepared); at each evaluation the integral, the flat map's
/// guards, then the command finite (reported as the torque).
impl<S: Lane> LaneLaw<S> for Px4Kernel<S> {
    type Input = Se3Input<S>;
    type State = Vector3<S>;
    /// Per axis 1 (integrate) or 0 (frozen at its clamp) for the step.
    type Hold = Vector3<S>;
    type Diag = Px4Diag<S>;
    type Prepared = (Se3Input<S>, InputChecks<S>);

    #[inline(always)]
    fn prepare(&self, input: &Se3Input<S>) -> (Self::Prepared, Mask<S>) {
        let checks = input.checks();
        ((*input, checks), checks.ok())
    }

    #[inline]
    fn prepare_error(&self, pre: &Self::Prepared, l: usize) -> Option<ControlError> {
        pre.1.lane_error(l)
    }

    #[inline(always)]
    fn hold(&self, integral: &Vector3<S>, pre: &Self::Prepared) -> Vector3<S> {
        let p = &self.params;
        let (_, e_v) = self.velocity_error(&pre.0);
        let (lim, zero) = (p.integral_limit_m_s2, S::zero());
        Vector3::from_fn(|i, _| {
            let rate = p.k_vel_int_per_s2[i] * e_v[i];
            let out = (integral[i].simd_ge(lim) & rate.simd_gt(zero))
                | (integral[i].simd_le(-lim) & rate.simd_lt(zero));
            zero.select(out, S::one())
        })
    }

    #[inline(always)]
    fn stage(
        &self,
        integral: &Vector3<S>,
        pre: &Self::Prepared,
        integrate: &Vector3<S>,
        d: &mut Vector3<S>,
    ) -> LaneStage<S, Px4Diag<S>> {
        let input = &pre.0;
        let (m, r, p) = (&input.meas, &input.reference, &self.params);
        let (v_sp, e_v) = self.velocity_error(input);
        let e = r.p_m - m.p_m;
        let lim = p.integral_limit_m_s2;
        let used = integral.map(|v| v.simd_max(-lim).simd_min(lim));
        let a_sp = r.a_m_s2 + p.k_vel_per_s.component_mul(&e_v) + used;
        *d = p
            .k_vel_int_per_s2
            .component_mul(&e_v)
            .component_mul(integrate);
        let mass = p.mass_estimate_kg;
        let mut f = a_sp * mass;
        f.z += mass * p.gravity_m_s2;
        let map = attitude_from_force(
            &ForceJet {
                f_n: f,
                f_dot: r.j_m_s3 * mass,
                f_ddot: r.s_m_s4 * mass,
            },
            [r.yaw_rad, r.yaw_rate_rad_s, r.yaw_acc_rad_s2],
            &m.q,
        );
        let t = &map.target;
        let e_q = attitude_error(&m.q, &t.q_d);
        let r_t = e_q.rotation_matrix(); // R̃: desired-frame vectors in the body frame
        let one = S::one();
        let s = (-one).select(e_q.w.simd_lt(S::zero()), one);
        let omega_sp =
            -p.k_att_per_s.component_mul(&e_q.v) * (c::<S>(2.0) * s) + r_t * t.omega_d_rad_s;
        let torque = p.inertia_estimate_kg_m2.component_mul(
            &(p.k_rate_per_s.component_mul(&(omega_sp - m.omega_rad_s))
                + r_t * t.omega_d_dot_rad_s2),
        );
        let thrust = f.dot(&thrust_axis(&m.q));
        // A lane whose flat map fails its guards fails the stage's checks (its thrust NaN);
        // `stage_error` names the guard.
        let nan = c::<S>(f64::NAN);
        LaneStage {
            command: Command {
                thrust_n: thrust.select(map.ok(&self.guards), nan),
                torque_nm: torque,
            },
            diag: Px4Diag {
                target: *t,
                force_n: f,
                e_m: e,
                v_sp_m_s: v_sp,
                omega_sp_rad_s: omega_sp,
                e_q,
                tilt: m.q.tilt_factor(),
                map,
            },
            state_sum: integral.sum(),
        }
    }

    fn stage_error(&self, st: &LaneStage<S, Px4Diag<S>>, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        if !lane(st.state_sum, l).is_finite() {
            return Some(ControlError::NonFinite { term: Term::State });
        }
        st.diag
            .map
            .lane_error(&self.guards, l)
            .or_else(|| super::se3::command_error(&st.command, l))
    }
}

/// The PX4-style cascade (module docs). Its state is the velocity integral (m/s²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Px4Cascade<T> {
    kernel: Px4Kernel<T>,
}

impl<T: Real> Px4Cascade<T> {
    /// The law with validated gains.
    pub fn new(params: Px4Params<T>) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            kernel: Px4Kernel {
                guards: FlatGuards::new(params.guard_force_min_n, params.guard_tilt_max_deg)?,
                params,
            },
        })
    }

    /// The validated gains.
    pub fn params(&self) -> &Px4Params<T> {
        &self.kernel.params
    }

    /// The lane kernel (width 1).
    pub fn kernel(&self) -> &Px4Kernel<T> {
        &self.kernel
    }
}

impl<T: Real> KernelLaw<T> for Px4Cascade<T> {
    type Kernel = Px4Kernel<T>;
    type Diag = Px4Diag<T>;

    fn kernel(&self) -> &Px4Kernel<T> {
        &self.kernel
    }

    fn diag(d: &Px4Diag<T>) -> Px4Diag<T> {
        *d
    }

    /// The velocity integral starts at zero, once the input guards pass.
    fn initial(&self, input: &Se3Input<T>) -> Result<Vector3<T>, ControlError> {
        prepare_scalar(&self.kernel, input).map(|_| Vector3::zeros())
    }
}

/// Every gain per lane: nothing is shared.
impl<T: Real> crate::batch::Batched<T> for Px4Cascade<T> {
    type Lanes<S: Lane> = Px4Kernel<S>;
    fn differ(_: &[Self]) -> Option<&'static str> {
        None
    }
    fn gather<S: Lane + nalgebra::SimdValue<Element = T>>(laws: &[Self]) -> Px4Kernel<S> {
        let k: [Px4Kernel<T>; crate::batch::MAX_LANES] =
            core::array::from_fn(|l| laws[l.min(laws.len() - 1)].kernel);
        Px4Kernel::gather(&k[..S::LANES])
    }
}
