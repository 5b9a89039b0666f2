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
}

/// Plant state: attitude `q`, body rate `ω` (rad/s), altitude `z` (m, up) and `ż` (m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    pub q: Quat<f64>,
    pub omega_rad_s: Vector3<f64>,
    pub z_m: f64,
    pub zdot_m_s: f64,
}

impl OdeState<f64> for PlantState {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            q: self.q.add_scaled(k, &d.q),
            omega_rad_s: self.omega_rad_s + d.omega_rad_s * k,
            z_m: self.z_m + k * d.z_m,
            zdot_m_s: self.zdot_m_s + k * d.zdot_m_s,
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
        PlantState {
            q: x.q.kinematics(w),
            omega_rad_s: moment.component_div(&p.inertia_kg_m2),
            z_m: x.zdot_m_s,
            zdot_m_s: zddot,
        }
    }
}
