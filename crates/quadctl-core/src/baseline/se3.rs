//! The full SE(3) tracking controller of Lee, Leok & McClamroch, "Geometric tracking control of a
//! quadrotor UAV on SE(3)", CDC 2010: position and attitude, **full state** (it reads the
//! velocity and ω, and the model `m̂`, `Ĵ`).
//!
//! In this crate's frames (z up; see [`super::geometric`] for the attitude mapping):
//! * `F = −k_x e_x − k_v e_v + m̂(g e3 + p̈_d)`, `e_x = p − p_d`, `e_v = v − v_d`; the thrust
//!   `f = F·b3` along the measured body z axis `b3 = R(q)ᵀ e3`;
//! * `b3_d = F/‖F‖`, `b1_d` from the heading `ψ_d` as in the paper ([`crate::position::flat`]);
//! * `ω_d`, `ω̇_d` need `Ḟ` and `F̈`, which contain the acceleration: Lee et al. take them as
//!   known; here they come from the model, `p̈ = (f/m̂) b3 − g e3` and its derivative through
//!   `ḃ3 = R(q)ᵀ(ω × e3)` and `ḟ = Ḟ·b3 + F·ḃ3` (exact for the plant without drag);
//! * the moment is [`super::geometric::so3_torque`], the law's SO(3) part.
//!
//! On the trajectory (zero errors, model known, no drag) `F = m̂(g e3 + p̈_d)`, `Ḟ = m̂ p⃛_d`,
//! `F̈ = m̂ p⁗_d` exactly, so the vehicle stays on it: the test of the implementation.

use nalgebra::Vector3;

use super::geometric::so3_torque;
use crate::controller::{Command, KernelLaw, LaneLaw, LaneStage, prepare_scalar};
use crate::error::{ControlError, ParamError, Term, positive, positive3};
use crate::full_state::InputChecks;
use crate::ode::Stateless;
use crate::position::{
    AttitudeTarget, FlatGuards, FlatMap, FlatSample, ForceJet, attitude_from_force,
};
use crate::quat::{Quat, cross};
use crate::scalar::{Lane, Mask, Real, c, finite, lane};

crate::defaults::params_type! {
    /// Gains of [`LeeSe3`].
    pub struct Se3Params<T> {
        /// `k_x` per inertial axis (N/m).
        pub k_x_n_per_m: Vector3<T>,
        /// `k_v` per axis (N·s/m).
        pub k_v_n_s_per_m: Vector3<T>,
        /// `m̂` (kg).
        pub mass_estimate_kg: T,
        /// `g` (m/s²) of the feed-forward.
        #[serde(default = "crate::defaults::nominal_g")]
        pub gravity_m_s2: T,
        /// `k_R` (N·m per unit of e_R).
        pub k_r_nm: Vector3<T>,
        /// `k_Ω` (N·m·s/rad).
        pub k_omega_nm_s: Vector3<T>,
        /// `Ĵ` (kg·m²).
        pub inertia_estimate_kg_m2: Vector3<T>,
        /// Smallest `‖F‖` accepted (N).
        pub guard_force_min_n: T,
        /// Largest desired tilt (deg).
        pub guard_tilt_max_deg: T,
    }
}

impl<T: Real> Se3Params<T> {
    /// The gains on a vehicle whose inertia is `s` times (per axis) and mass `r` times this
    /// one's, by the similarity rule (`docs/vehicles.md`): the position gains, `m̂` and the force
    /// guard times `r`, the attitude gains and `Ĵ` times `s`.
    pub fn scale_gains(&mut self, s: &Vector3<T>, r: T) {
        self.k_x_n_per_m *= r;
        self.k_v_n_s_per_m *= r;
        self.mass_estimate_kg *= r;
        self.guard_force_min_n *= r;
        self.k_r_nm.component_mul_assign(s);
        self.k_omega_nm_s.component_mul_assign(s);
        self.inertia_estimate_kg_m2.component_mul_assign(s);
    }

    /// Checks every gain (the error names the field).
    pub fn validate(&self) -> Result<(), ParamError> {
        positive3(
            ["k_x_n_per_m[0]", "k_x_n_per_m[1]", "k_x_n_per_m[2]"],
            &self.k_x_n_per_m,
        )?;
        positive3(
            ["k_v_n_s_per_m[0]", "k_v_n_s_per_m[1]", "k_v_n_s_per_m[2]"],
            &self.k_v_n_s_per_m,
        )?;
        positive("mass_estimate_kg", self.mass_estimate_kg)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive3(["k_r_nm[0]", "k_r_nm[1]", "k_r_nm[2]"], &self.k_r_nm)?;
        positive3(
            ["k_omega_nm_s[0]", "k_omega_nm_s[1]", "k_omega_nm_s[2]"],
            &self.k_omega_nm_s,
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

    /// Gains by pole placement from the vehicle's `m` and `J`: a double translational pole at
    /// `−ω_p` (`k_x = m ω_p²`, `k_v = 2 m ω_p`) and a double rotational pole at `−ω_a`
    /// (`e_R ≈ θ` for a small rotation θ, so `k_R = J ω_a²`, `k_Ω = 2 J ω_a`); guards 0.1 m g
    /// and 60°.
    pub fn pole_placement(mass_kg: T, inertia_kg_m2: Vector3<T>, omega_p: T, omega_a: T) -> Self {
        let two = c::<T>(2.0);
        Self {
            k_x_n_per_m: Vector3::repeat(mass_kg * omega_p * omega_p),
            k_v_n_s_per_m: Vector3::repeat(two * mass_kg * omega_p),
            mass_estimate_kg: mass_kg,
            gravity_m_s2: c(crate::defaults::NOMINAL_G_M_S2),
            k_r_nm: inertia_kg_m2 * (omega_a * omega_a),
            k_omega_nm_s: inertia_kg_m2 * (two * omega_a),
            inertia_estimate_kg_m2: inertia_kg_m2,
            guard_force_min_n: mass_kg * c(0.981),
            guard_tilt_max_deg: c(60.0),
        }
    }
}

pub use crate::measurement::FullPoseMeasurement;
use crate::measurement::{Measurement, Sensed};

/// Input of [`LeeSe3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3Input<T> {
    /// What it measures (velocities included).
    pub meas: FullPoseMeasurement<T>,
    /// The flat reference.
    pub reference: FlatSample<T>,
}

impl<T: nalgebra::Scalar + Copy> Se3Input<T> {
    /// The input from the canonical measurement: all of it.
    #[inline(always)]
    pub fn new(m: &Measurement<T>, reference: FlatSample<T>) -> Self {
        Se3Input {
            meas: FullPoseMeasurement::sensed(m),
            reference,
        }
    }
}

impl<S: Lane> Se3Input<S> {
    /// The input guards' terms, per lane (see [`InputChecks`]): measurement, then reference.
    #[inline(always)]
    #[allow(clippy::eq_op)] // `x − x` is the test
    pub fn checks(&self) -> InputChecks<S> {
        let m = &self.meas;
        let meas = m.q.w + m.q.v.sum() + m.omega_rad_s.sum() + m.p_m.sum() + m.v_m_s.sum();
        let refs = self.reference.finiteness_sum();
        // `x − x`: 0 when the sum is finite, NaN otherwise (the form `InputChecks` reads).
        InputChecks {
            meas: meas - meas,
            reference: refs - refs,
        }
    }
}

/// The command check of a full-pose law, lane `l`: thrust and torque finite (a failure is
/// reported as the torque, as the scalar laws always did).
pub(crate) fn command_error<S: Lane>(cmd: &Command<S>, l: usize) -> Option<ControlError> {
    use nalgebra::ComplexField;
    let sum = lane(cmd.thrust_n + cmd.torque_nm.sum(), l);
    (!sum.is_finite()).then_some(ControlError::NonFinite { term: Term::Torque })
}

impl<T: Real> Se3Input<T> {
    /// The input guards of a full-pose law: the measurement, then the reference, finite.
    pub fn check(&self) -> Result<(), ControlError> {
        self.checks().lane_error(0).map_or(Ok(()), Err)
    }
}

crate::fields::lane_struct! {
    signal;
    /// Diagnostics of [`LeeSe3`].
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Se3Diag<T> {
        /// The attitude target.
        pub target: AttitudeTarget<T>,
        /// `F` (N, inertial).
        pub force_n: Vector3<T>,
        /// `p_d − p` (m), the sign of (69).
        pub e_m: Vector3<T>,
        /// `e_q` of (8) against the target.
        pub e_q: Quat<T>,
        /// `cos θ cos φ` of the measured attitude.
        pub tilt: T,
    }
}

/// The whole evaluation of a stateless full-pose law (its command depends on the input alone)
/// with what its guards read, in their order: the input's finiteness, the flat map's guards,
/// the command's finiteness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PosePrepared<T, D> {
    /// The command.
    pub command: Command<T>,
    /// Its diagnostics.
    pub diag: D,
    /// The input guards' terms.
    pub checks: InputChecks<T>,
    /// The flat map (its guards).
    pub map: FlatMap<T>,
}

impl<S: Lane, D> PosePrepared<S, D> {
    /// Per lane: every guard passes.
    #[inline(always)]
    pub fn ok(&self, g: &FlatGuards<S>) -> Mask<S> {
        self.checks.ok()
            & self.map.ok(g)
            & finite(self.command.thrust_n + self.command.torque_nm.sum())
    }

    /// The first failed guard of lane `l`, in order: measurement, reference, the flat map's
    /// (force, tilt, target), the command (reported as the torque).
    pub fn lane_error(&self, g: &FlatGuards<S>, l: usize) -> Option<ControlError> {
        self.checks
            .lane_error(l)
            .or_else(|| self.map.lane_error(g, l))
            .or_else(|| command_error(&self.command, l))
    }
}

crate::fields::lane_struct! {
    params;
    /// The lane kernel of [`LeeSe3`]: its gains and its flat map's guards (one lane per run; at
    /// width 1 the scalar law).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Se3Kernel<T> {
        /// The gains.
        pub params: Se3Params<T>,
        /// The flat map's guards.
        pub guards: FlatGuards<T>,
    }
}

impl<S: Lane> Se3Kernel<S> {
    /// Command, diagnostics and flat map for `input`, every guard aside.
    #[inline(always)]
    pub fn law(&self, input: &Se3Input<S>) -> (Command<S>, Se3Diag<S>, FlatMap<S>) {
        let (m, r, p) = (&input.meas, &input.reference, &self.params);
        let mass = p.mass_estimate_kg;
        let (e_x, e_v) = (m.p_m - r.p_m, m.v_m_s - r.v_m_s);
        let mut f = -p.k_x_n_per_m.component_mul(&e_x) - p.k_v_n_s_per_m.component_mul(&e_v)
            + r.a_m_s2 * mass;
        f.z += mass * p.gravity_m_s2;
        let b3 = crate::position::thrust_axis(&m.q);
        let thrust = f.dot(&b3);
        // The model's acceleration and its derivative (module docs).
        let mut acc = b3 * (thrust / mass);
        acc.z -= p.gravity_m_s2;
        let w = &m.omega_rad_s;
        let b3_dot = m.q.rotation_matrix().transpose() * cross(w, &Vector3::z());
        let f_dot = -p.k_x_n_per_m.component_mul(&e_v)
            - p.k_v_n_s_per_m.component_mul(&(acc - r.a_m_s2))
            + r.j_m_s3 * mass;
        let thrust_dot = f_dot.dot(&b3) + f.dot(&b3_dot);
        let jerk = (b3 * thrust_dot + b3_dot * thrust) / mass;
        let f_ddot = -p.k_x_n_per_m.component_mul(&(acc - r.a_m_s2))
            - p.k_v_n_s_per_m.component_mul(&(jerk - r.j_m_s3))
            + r.s_m_s4 * mass;
        let map = attitude_from_force(
            &ForceJet {
                f_n: f,
                f_dot,
                f_ddot,
            },
            [r.yaw_rad, r.yaw_rate_rad_s, r.yaw_acc_rad_s2],
            &m.q,
        );
        let t = &map.target;
        let (torque, e_q) = so3_torque(
            &m.q,
            w,
            &t.q_d,
            &t.omega_d_rad_s,
            &t.omega_d_dot_rad_s2,
            [&p.k_r_nm, &p.k_omega_nm_s, &p.inertia_estimate_kg_m2],
        );
        let cmd = Command {
            thrust_n: thrust,
            torque_nm: torque,
        };
        let diag = Se3Diag {
            target: *t,
            force_n: f,
            e_m: -e_x,
            e_q,
            tilt: m.q.tilt_factor(),
        };
        (cmd, diag, map)
    }
}

/// Lee et al.'s SE(3) law over the lane scalar: stateless, its whole evaluation prepared from
/// the input (the scalar [`LeeSe3`] runs it at width 1).
impl<S: Lane> LaneLaw<S> for Se3Kernel<S> {
    type Input = Se3Input<S>;
    type State = Stateless;
    type Hold = ();
    type Diag = Se3Diag<S>;
    type Prepared = PosePrepared<S, Se3Diag<S>>;

    #[inline(always)]
    fn prepare(&self, input: &Se3Input<S>) -> (Self::Prepared, Mask<S>) {
        let (command, diag, map) = self.law(input);
        let pre = PosePrepared {
            command,
            diag,
            checks: input.checks(),
            map,
        };
        (pre, pre.ok(&self.guards))
    }

    #[inline]
    fn prepare_error(&self, pre: &Self::Prepared, l: usize) -> Option<ControlError> {
        pre.lane_error(&self.guards, l)
    }

    #[inline(always)]
    fn hold(&self, _: &Stateless, _: &Self::Prepared) {}

    #[inline(always)]
    fn stage(
        &self,
        _: &Stateless,
        pre: &Self::Prepared,
        _: &(),
        _: &mut Stateless,
    ) -> LaneStage<S, Se3Diag<S>> {
        LaneStage {
            command: pre.command,
            diag: pre.diag,
            state_sum: S::zero(),
        }
    }
}

/// Lee, Leok & McClamroch's SE(3) controller (stateless, full state; see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LeeSe3<T> {
    kernel: Se3Kernel<T>,
}

impl<T: Real> LeeSe3<T> {
    /// The law with validated gains.
    pub fn new(params: Se3Params<T>) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            kernel: Se3Kernel {
                guards: FlatGuards::new(params.guard_force_min_n, params.guard_tilt_max_deg)?,
                params,
            },
        })
    }

    /// The validated gains.
    pub fn params(&self) -> &Se3Params<T> {
        &self.kernel.params
    }

    /// The lane kernel (width 1).
    pub fn kernel(&self) -> &Se3Kernel<T> {
        &self.kernel
    }

    /// The command and diagnostics for `input`.
    pub fn command(&self, input: &Se3Input<T>) -> Result<(Command<T>, Se3Diag<T>), ControlError> {
        prepare_scalar(&self.kernel, input).map(|p| (p.command, p.diag))
    }
}

impl<T: Real> KernelLaw<T> for LeeSe3<T> {
    type Kernel = Se3Kernel<T>;
    type Diag = Se3Diag<T>;

    fn kernel(&self) -> &Se3Kernel<T> {
        &self.kernel
    }

    fn diag(d: &Se3Diag<T>) -> Se3Diag<T> {
        *d
    }

    /// Stateless, once the input guards and the command's checks pass (its whole evaluation is
    /// prepared).
    fn initial(&self, input: &Se3Input<T>) -> Result<Stateless, ControlError> {
        prepare_scalar(&self.kernel, input).map(|_| Stateless)
    }
}

/// Every gain per lane: nothing is shared.
impl<T: Real> crate::batch::Batched<T> for LeeSe3<T> {
    type Lanes<S: Lane> = Se3Kernel<S>;
    fn differ(_: &[Self]) -> Option<&'static str> {
        None
    }
    fn gather<S: Lane + nalgebra::SimdValue<Element = T>>(laws: &[Self]) -> Se3Kernel<S> {
        let k: [Se3Kernel<T>; crate::batch::MAX_LANES] =
            core::array::from_fn(|l| laws[l.min(laws.len() - 1)].kernel);
        Se3Kernel::gather(&k[..S::LANES])
    }
}
