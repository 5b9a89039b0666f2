//! Moving a scenario onto another vehicle (`quadctl … --vehicle NAME`) by the
//! similarity rule of `docs/vehicles.md`.
//!
//! The closed loop of (1) is `J ω̇ = −ω × Jω + N(ω) + τ + τ_d` and `m z̈ = … + u cosθcosφ + d_z`.
//! A controller whose torque is `S τ₀(e)` with `S = diag(J)/diag(J₀)` on a vehicle `J`, facing
//! `S τ_d₀`, gives `ω̇ = J₀⁻¹(τ₀(e) + τ_d₀) + J⁻¹(N(ω) − ω × Jω)`: the error dynamics of `τ₀` on
//! `J₀` apart from the vehicle's own damping and gyroscopic terms (the NN's business), which
//! vanish with ω and, for `J ∝ J₀`, are the same per unit inertia. Likewise forces with
//! `r = m/m₀`. So every torque-like gain scales with `S`, every force-like gain with `r`,
//! kinematic gains (filter bandwidths, poles in 1/s, α's, ε's) not at all, and the disturbances
//! of the scenario with the same `S` and `r` (a disturbance per unit inertia and mass that is
//! the paper's). Laws whose gains carry a unit coefficient ((29)/(39): `(k2+1) r_f`, the barrier
//! term; RISE's `k_s + 1`) take the rule as an output scale (`torque_scale`, `force_scale`).

use crate::config::{LawConfig, PositionConfig, Scenario, Xian2015Config};
use crate::disturbance::Disturbances;
use crate::error::ConfigError;
use crate::vehicle::{VehicleConfig, VehicleRef};

/// `S = diag(J)/diag(J₀)` and `r = m/m₀` between two vehicles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// Per body axis, `J_i/J₀_i`.
    pub s: [f64; 3],
    /// `m/m₀`.
    pub r: f64,
}

impl Similarity {
    /// From `(m₀, J₀)` to `(m, J)`.
    pub fn between(from: (f64, [f64; 3]), to: (f64, [f64; 3])) -> Self {
        Self {
            s: core::array::from_fn(|i| to.1[i] / from.1[i]),
            r: to.0 / from.0,
        }
    }

    /// The identity (the same vehicle).
    pub fn is_identity(&self) -> bool {
        self.s == [1.0; 3] && self.r == 1.0
    }

    /// `S` as a vector (per body axis).
    pub(crate) fn s3(&self) -> nalgebra::Vector3<f64> {
        nalgebra::Vector3::from(self.s)
    }
}

/// How `--vehicle` treats the scenario's gains and disturbances.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum VehicleScaling {
    /// Scale gains and disturbances by [`Similarity`] (default): the scenario's error dynamics
    /// on the new vehicle.
    #[default]
    Similar,
    /// Replace the vehicle only; gains and disturbances stay as written (in N, N·m).
    None,
}

/// The paper's law's gains moved by `k` (composes with a scale already there).
pub fn scale_xian(c: &mut Xian2015Config, k: Similarity) {
    for i in 0..3 {
        c.torque_scale[i] *= k.s[i];
    }
    c.force_scale *= k.r;
    c.mass_estimate_kg *= k.r;
}

/// The output-feedback position loop's gains moved by `k`.
pub fn scale_position(p: &mut PositionConfig, k: Similarity) {
    p.force_scale *= k.r;
    p.mass_estimate_kg *= k.r;
    p.guard_force_min_n *= k.r;
}

/// A law's gains moved by `k`: torque-like gains and inertia estimates by `S`, force-like gains
/// and mass estimates by `r` (for the baselines' pole placement this is the placement on the new
/// vehicle: `K ∝ J`, `k ∝ m`). Each law's rule is its registry entry's ([`LawConfig::scale`]).
pub fn scale_law(law: &mut LawConfig, k: Similarity) {
    law.scale(k);
}

/// The disturbances moved by `k`: torques per axis by `S`, the force by `r`.
pub fn scale_disturbances(d: &mut Disturbances, k: Similarity) {
    for i in 0..3 {
        d.torque_nm[i] = d.torque_nm[i].scaled(k.s[i]);
    }
    d.force_z_n = d.force_z_n.scaled(k.r);
}

impl Scenario {
    /// This scenario on `vehicle`: the plant's and the actuators' vehicle keys replaced
    /// ([`VehicleConfig::apply`]), and with [`VehicleScaling::Similar`] the gains (the position
    /// loop's too) and the disturbances moved by the [`Similarity`] from the scenario's plant to
    /// the vehicle. The reference, initial state, sensors, timing and saturation policy stay.
    ///
    /// ```
    /// use quadctl_sim::transfer::VehicleScaling;
    /// let paper = quadctl_sim::presets::load("xian2015", &[])?;
    /// let cf = quadctl_sim::vehicle::builtin("crazyflie2")?;
    /// let sc = paper.on_vehicle(&cf, VehicleScaling::Similar)?;
    /// assert_eq!(sc.plant.mass_kg, 0.027);
    /// // The paper's 0.2 N·m disturbance per 1.25 kg·m², on 16.57e-6 kg·m².
    /// let amp = sc.disturbance.torque_nm[0].bound();
    /// assert!((amp - 0.2 * 16.571710e-6 / 1.25).abs() < 1e-18);
    /// // Back on the paper's vehicle: the paper's scenario again (but for the recorded vehicle).
    /// let back = sc.on_vehicle(&quadctl_sim::vehicle::builtin("xian2015")?, VehicleScaling::Similar)?;
    /// assert!((back.disturbance.torque_nm[0].bound() - 0.2).abs() < 1e-15);
    /// # Ok::<(), quadctl_sim::ConfigError>(())
    /// ```
    pub fn on_vehicle(
        &self,
        vehicle: &VehicleConfig,
        scaling: VehicleScaling,
    ) -> Result<Scenario, ConfigError> {
        vehicle.validate()?;
        let mut sc = self.clone();
        let k = Similarity::between(
            (self.plant.mass_kg, self.plant.inertia_kg_m2),
            (vehicle.mass_kg, vehicle.inertia_kg_m2),
        );
        vehicle.apply(&mut sc.plant, &mut sc.actuators);
        if scaling == VehicleScaling::Similar
            && vehicle.thrust_limits_n().is_none()
            && let Some(l) = sc.actuators.thrust_limits_n.as_mut()
        {
            // Limits the vehicle does not give are the scenario's, moved like a force.
            *l = l.map(|f| f * k.r);
        }
        sc.vehicle = Some(match crate::vehicle::builtin(&vehicle.name) {
            Ok(b) if b == *vehicle => VehicleRef::Named(vehicle.name.clone()),
            _ => VehicleRef::Inline(Box::new(vehicle.clone())),
        });
        if scaling == VehicleScaling::Similar && !k.is_identity() {
            scale_law(&mut sc.controller.law, k);
            if let Some(p) = sc.controller.position.as_mut() {
                scale_position(p, k);
            }
            scale_disturbances(&mut sc.disturbance, k);
        }
        if !sc.description.is_empty() {
            sc.description.push(' ');
        }
        sc.description.push_str(&format!(
            "On vehicle `{}`{}.",
            vehicle.name,
            match scaling {
                VehicleScaling::Similar => " (gains and disturbances by the similarity rule)",
                VehicleScaling::None => " (gains and disturbances as written)",
            }
        ));
        Ok(sc)
    }
}
