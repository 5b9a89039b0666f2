//! The attitude + altitude plant of (1) with the aerodynamic damping of (87)/R12.

use nalgebra::Vector3;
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
    /// `g1…g6` of (87) (N·m·s/rad). Paper: 0.065 each.
    pub damping_g: [f64; 6],
    pub damping_sign: DampingSign,
    pub model: PlantModel,
}

/// Plant state: attitude `q`, body rate `ω` (rad/s), altitude `z` (m, up) and `ż` (m/s), and the
/// horizontal position and velocity (inertial x, y; constant with [`PlantModel::Altitude`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    pub q: Quat<f64>,
    pub omega_rad_s: Vector3<f64>,
    pub z_m: f64,
    pub zdot_m_s: f64,
    pub xy_m: [f64; 2],
    pub xy_dot_m_s: [f64; 2],
}

impl OdeState<f64> for PlantState {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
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

/// External disturbances acting at one instant: `τ_d` (N·m, body) and `d_z` (N, inertial z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisturbanceValue {
    pub torque_nm: Vector3<f64>,
    pub force_z_n: f64,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plant {
    pub params: PlantParams,
}

impl Plant {
    /// `N(ω)` of (87) with R12: `N_i = (g_{2i−1} + g_{2i} |ω_i|) ω_i`, before the sign of (1).
    #[inline]
    pub fn damping_moment(&self, omega: &Vector3<f64>) -> Vector3<f64> {
        let g = &self.params.damping_g;
        Vector3::from_fn(|i, _| (g[2 * i] + g[2 * i + 1] * omega[i].abs()) * omega[i])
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
        let p = &self.params;
        let w = &x.omega_rad_s;
        let jw = p.inertia_kg_m2.component_mul(w);
        let n = self.damping_moment(w);
        let n = match p.damping_sign {
            DampingSign::Paper => n,
            DampingSign::Dissipative => -n,
        };
        let moment = jw.cross(w) + n + cmd.torque_nm + d.torque_nm; // S(Jω)ω = (Jω) × ω
        let zddot = (-p.kz_n_s_per_m * x.zdot_m_s - p.mass_kg * p.gravity_m_s2
            + x.q.tilt_factor() * cmd.thrust_n
            + d.force_z_n)
            / p.mass_kg;
        let (xy_m, xy_dot_m_s) = match p.model {
            PlantModel::Altitude => ([0.0; 2], [0.0; 2]),
            PlantModel::SixDof => {
                // Third row of R(q) (inertial → body) = body z axis in inertial coordinates.
                let (q0, q1, q2, q3) = (x.q.w, x.q.v.x, x.q.v.y, x.q.v.z);
                let b3 = [2.0 * (q1 * q3 + q0 * q2), 2.0 * (q2 * q3 - q0 * q1)];
                let acc = |i: usize| {
                    (b3[i] * cmd.thrust_n - p.kz_n_s_per_m * x.xy_dot_m_s[i]) / p.mass_kg
                };
                (x.xy_dot_m_s, [acc(0), acc(1)])
            }
        };
        PlantState {
            q: x.q.kinematics(w),
            omega_rad_s: moment.component_div(&p.inertia_kg_m2),
            z_m: x.zdot_m_s,
            zdot_m_s: zddot,
            xy_m,
            xy_dot_m_s,
        }
    }
}
