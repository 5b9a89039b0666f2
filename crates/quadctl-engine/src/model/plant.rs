//! The attitude + altitude plant of (1) with the aerodynamic damping of (87)/R12.

use nalgebra::Vector3;
use quadctl_core::measurement::{Measurement, OutputMeasurement};
use quadctl_core::scalar::{Lane, c, gather, lane, v3};
use quadctl_core::{Command, OdeState, Quat};

/// Sign with which the damping moment `N(ω)` of (87) enters (1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DampingSign {
    /// `J ω̇ = … + N(ω) …` as printed in (1) (R12 keeps it).
    Paper,
    /// `J ω̇ = … − N(ω) …`: physically dissipative damping.
    Dissipative,
}

/// Which translational dynamics the plant carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantModel {
    /// The paper's scope (1): attitude and altitude only; x and y stay at their initial values.
    Altitude,
    /// Full 6-DOF: thrust along the body z axis drives x, y and z; the lateral drift that the
    /// paper's attitude + altitude scope leaves uncontrolled becomes visible.
    SixDof,
}

/// Physical parameters of (1), SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantParams {
    /// `m` (kg). Paper: 2.
    pub mass_kg: f64,
    /// Diagonal of `J` (kg·m²). Paper (86): [1.25, 1.25, 2.5].
    pub inertia_kg_m2: Vector3<f64>,
    /// `k_z` (N·s/m). Paper: 0.01.
    pub kz_n_s_per_m: f64,
    /// `g` (m/s²). Paper: 9.81.
    pub gravity_m_s2: f64,
    /// `g1…g6` of (87)/R12, `N_i = (g_{2i−1} + g_{2i} |ω_i|) ω_i`: `g_{2i−1}` in N·m·s/rad, `g_{2i}` in
    /// N·m·s²/rad². Paper: 0.065 each.
    pub damping_g: [f64; 6],
    /// Sign of `N(ω)` in (1) (`plant.damping_sign`).
    pub damping_sign: DampingSign,
    /// Attitude + altitude only, or full 6-DOF (`plant.model`).
    pub model: PlantModel,
}

/// Plant state: attitude `q`, body rate `ω` (rad/s), altitude `z` (m, up) and `ż` (m/s), and the
/// horizontal position and velocity (inertial x, y; constant with [`PlantModel::Altitude`]).
/// Generic over the lane scalar: `PlantState<F64x4>` is four runs' states, one per lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState<T = f64> {
    /// Attitude `q` of (3)/(4) (unit, scalar first, renormalised after each step).
    pub q: Quat<T>,
    /// Body rate `ω` (rad/s, body frame).
    pub omega_rad_s: Vector3<T>,
    /// Altitude `z` (m, up).
    pub z_m: T,
    /// Vertical speed `ż` (m/s, up).
    pub zdot_m_s: T,
    /// Horizontal position `[x, y]` (m, inertial).
    pub xy_m: [T; 2],
    /// Horizontal velocity `[ẋ, ẏ]` (m/s, inertial).
    pub xy_dot_m_s: [T; 2],
}

impl<T: nalgebra::Scalar + Copy> PlantState<T> {
    /// What the laws are given at an instant (the canonical measurement of the sensor
    /// boundary, `quadctl_core::measurement`): the sensors' `q` and `z`, the true ω, horizontal
    /// position and velocity and `ż`. Each law's input takes only what its type holds of it.
    #[inline(always)]
    pub fn measured(&self, sensor: &OutputMeasurement<T>) -> Measurement<T> {
        Measurement {
            q: sensor.q,
            omega_rad_s: self.omega_rad_s,
            p_m: Vector3::new(self.xy_m[0], self.xy_m[1], sensor.z_m),
            v_m_s: Vector3::new(self.xy_dot_m_s[0], self.xy_dot_m_s[1], self.zdot_m_s),
        }
    }
}

impl<S: Lane> OdeState<S> for PlantState<S> {
    #[inline(always)]
    fn add_scaled(&self, k: S, d: &Self) -> Self {
        Self {
            q: self.q.add_scaled(k, &d.q),
            omega_rad_s: self.omega_rad_s + d.omega_rad_s * k,
            z_m: self.z_m + k * d.z_m,
            zdot_m_s: self.zdot_m_s + k * d.zdot_m_s,
            xy_m: [self.xy_m[0] + k * d.xy_m[0], self.xy_m[1] + k * d.xy_m[1]],
            xy_dot_m_s: [
                self.xy_dot_m_s[0] + k * d.xy_dot_m_s[0],
                self.xy_dot_m_s[1] + k * d.xy_dot_m_s[1],
            ],
        }
    }
}

impl PlantState {
    /// Every component finite (the runner's `non_finite_state` guard).
    pub fn is_finite(&self) -> bool {
        self.q
            .to_array()
            .iter()
            .chain(self.omega_rad_s.iter())
            .all(|v| v.is_finite())
            && self.z_m.is_finite()
            && self.zdot_m_s.is_finite()
            && self
                .xy_m
                .iter()
                .chain(&self.xy_dot_m_s)
                .all(|v| v.is_finite())
    }
}

impl<S: Lane> PlantState<S> {
    /// `f` of every component, in the order `q0…q3, ω, z, ż, x, y, ẋ, ẏ`.
    #[inline(always)]
    pub fn map<U>(&self, f: impl Fn(S) -> U) -> PlantState<U> {
        PlantState {
            q: Quat {
                w: f(self.q.w),
                v: Vector3::new(f(self.q.v.x), f(self.q.v.y), f(self.q.v.z)),
            },
            omega_rad_s: Vector3::new(
                f(self.omega_rad_s.x),
                f(self.omega_rad_s.y),
                f(self.omega_rad_s.z),
            ),
            z_m: f(self.z_m),
            zdot_m_s: f(self.zdot_m_s),
            xy_m: [f(self.xy_m[0]), f(self.xy_m[1])],
            xy_dot_m_s: [f(self.xy_dot_m_s[0]), f(self.xy_dot_m_s[1])],
        }
    }

    /// Lane `l` as a scalar state.
    #[inline]
    pub fn lane(&self, l: usize) -> PlantState<S::Element> {
        self.map(|x| lane(x, l))
    }

    /// The sum of the components: finite when every component is (the per-step test of
    /// [`PlantState::is_finite`], which runs only where the sum is not finite).
    #[inline(always)]
    pub fn finiteness_sum(&self) -> S {
        self.q.w
            + self.q.v.sum()
            + self.omega_rad_s.sum()
            + self.z_m
            + self.zdot_m_s
            + self.xy_m[0]
            + self.xy_m[1]
            + self.xy_dot_m_s[0]
            + self.xy_dot_m_s[1]
    }
}

/// External disturbances acting at one instant: `τ_d` (N·m, body) and `d_z` (N, inertial z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceValue {
    /// Disturbance torque `τ_d` of (1)/(92) (N·m, body frame).
    pub torque_nm: Vector3<f64>,
    /// Disturbance force `d_z` of (1)/(92) (N, inertial z, up).
    pub force_z_n: f64,
}

/// The numbers of (1) and (87) as lane values: the plant kernel, written once. The scalar
/// [`Plant`] evaluates it at width 1; the lock-step engine at `F64x4`/`F32x8` with each lane's own
/// parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantLanes<S> {
    /// `m` (kg).
    pub mass_kg: S,
    /// Diagonal of `J` (kg·m²).
    pub inertia_kg_m2: Vector3<S>,
    /// `k_z` (N·s/m).
    pub kz_n_s_per_m: S,
    /// `g` (m/s²).
    pub gravity_m_s2: S,
    /// `g1…g6` of (87)/R12, `N_i = (g_{2i−1} + g_{2i} |ω_i|) ω_i`: `g_{2i−1}` in N·m·s/rad,
    /// `g_{2i}` in N·m·s²/rad².
    pub damping_g: [S; 6],
    /// +1 for the paper's `+N(ω)`, −1 for the dissipative sign (an exact sign flip).
    pub damping_factor: S,
    /// [`PlantModel::SixDof`] (shared by a batch).
    pub six_dof: bool,
}

impl<S: Lane> PlantLanes<S> {
    /// Lane `l` from `p[l]` (a shorter slice repeats its last entry); the model is `p[0]`'s.
    #[inline]
    pub fn gather(p: &[&PlantParams]) -> Self {
        #[inline(always)]
        fn g<S: Lane>(p: &[&PlantParams], f: impl Fn(&PlantParams) -> f64) -> S {
            gather::<S>(|l| c(f(p[l.min(p.len() - 1)])))
        }
        Self {
            mass_kg: g(p, |p| p.mass_kg),
            inertia_kg_m2: Vector3::from_fn(|i, _| g(p, |p| p.inertia_kg_m2[i])),
            kz_n_s_per_m: g(p, |p| p.kz_n_s_per_m),
            gravity_m_s2: g(p, |p| p.gravity_m_s2),
            damping_g: core::array::from_fn(|i| g(p, |p| p.damping_g[i])),
            damping_factor: g(p, |p| match p.damping_sign {
                DampingSign::Paper => 1.0,
                DampingSign::Dissipative => -1.0,
            }),
            six_dof: p[0].model == PlantModel::SixDof,
        }
    }

    /// `N(ω)` of (87) with R12: `N_i = (g_{2i−1} + g_{2i} |ω_i|) ω_i`, before the sign of (1).
    #[inline(always)]
    pub fn damping_moment(&self, omega: &Vector3<S>) -> Vector3<S> {
        let g = &self.damping_g;
        v3(|i| (g[2 * i] + g[2 * i + 1] * omega[i].simd_abs()) * omega[i])
    }

    /// The right-hand side of (1) and (4) (see [`Plant::derivative`]) with the disturbance
    /// torque `d_tau` (body) and force `d_f` (inertial z).
    #[inline(always)]
    pub fn derivative(
        &self,
        x: &PlantState<S>,
        cmd: &Command<S>,
        d_tau: &Vector3<S>,
        d_f: S,
    ) -> PlantState<S> {
        let w = &x.omega_rad_s;
        let jw = self.inertia_kg_m2.component_mul(w);
        let n = self.damping_moment(w) * self.damping_factor;
        let moment = quadctl_core::quat::cross(&jw, w) + n + cmd.torque_nm + d_tau; // S(Jω)ω = (Jω) × ω
        let (m, kz) = (self.mass_kg, self.kz_n_s_per_m);
        let zddot =
            (-kz * x.zdot_m_s - m * self.gravity_m_s2 + x.q.tilt_factor() * cmd.thrust_n + d_f) / m;
        let (xy_m, xy_dot_m_s) = if self.six_dof {
            // Third row of R(q) (inertial → body) = body z axis in inertial coordinates.
            let (q0, q1, q2, q3) = (x.q.w, x.q.v.x, x.q.v.y, x.q.v.z);
            let two = c::<S>(2.0);
            let b3 = [two * (q1 * q3 + q0 * q2), two * (q2 * q3 - q0 * q1)];
            let acc = |i: usize| (b3[i] * cmd.thrust_n - kz * x.xy_dot_m_s[i]) / m;
            (x.xy_dot_m_s, [acc(0), acc(1)])
        } else {
            ([S::zero(); 2], [S::zero(); 2])
        };
        PlantState {
            q: x.q.kinematics(w),
            omega_rad_s: moment.component_div(&self.inertia_kg_m2),
            z_m: x.zdot_m_s,
            zdot_m_s: zddot,
            xy_m,
            xy_dot_m_s,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
/// The plant of (1) and (4) with the damping of (87)/R12: [`Plant::derivative`].
pub struct Plant {
    /// Its physical parameters.
    pub params: PlantParams,
}

impl Plant {
    /// `N(ω)` of (87) with R12: `N_i = (g_{2i−1} + g_{2i} |ω_i|) ω_i`, before the sign of (1).
    #[inline]
    pub fn damping_moment(&self, omega: &Vector3<f64>) -> Vector3<f64> {
        PlantLanes::<f64>::gather(&[&self.params]).damping_moment(omega)
    }

    /// The right-hand side of (1) and (4):
    /// `q̇ = ½B(q)ω`, `J ω̇ = S(Jω)ω ± N(ω) + τ + τ_d`, `m z̈ = −k_z ż − m g + cosθcosφ u + d_z`.
    /// With [`PlantModel::SixDof`] also `m ẍ = b3,x u − k_z ẋ`, `m ÿ = b3,y u − k_z ẏ`, where
    /// `b3 = R(q)ᵀ e3` is the body z axis in inertial coordinates (its z component is the tilt
    /// factor, so z is the same in both models); the paper gives no lateral drag, `k_z` is reused.
    #[inline]
    pub fn derivative(
        &self,
        x: &PlantState,
        cmd: &Command<f64>,
        d: &DisturbanceValue,
    ) -> PlantState {
        PlantLanes::<f64>::gather(&[&self.params]).derivative(x, cmd, &d.torque_nm, d.force_z_n)
    }
}
