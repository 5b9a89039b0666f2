//! Building what a scenario flies: its law (validated once) and the [`Simulation`].

use nalgebra::{SMatrix, SVector, Vector3};
use quadctl_core::ofb::{Guards, Xian2015Params};
use quadctl_core::{QuadMixer, Quat, RotorLimits};
use rand::{RngExt, SeedableRng};

use crate::actuators::Actuators;
use crate::config::{Scenario, Timing, VbarConfig, Xian2015Config};
use crate::error::ConfigError;
use crate::law::AnyLaw;
use crate::plant::{Plant, PlantParams, PlantState};
use crate::runner::{Mode, Simulation, SimulationParts, StepParams};

use super::scenario::{NOMINAL_G_M_S2, steps_per_period, xian2015_vbar};

impl Scenario {
    /// The law this scenario flies, its parameters validated.
    pub fn law(&self) -> Result<AnyLaw, ConfigError> {
        // Core field names → config keys where they differ.
        let bad = |e: quadctl_core::ParamError| {
            let key = match e.field {
                "guards.e0_min" | "e0_min" => "guard_e0_min",
                "guards.tilt_min" | "tilt_min" | "altitude.tilt_min" => "guard_tilt_min",
                "gravity_ff_n" => "mass_estimate_kg",
                f => f,
            };
            ConfigError::invalid(format!("controller.{key}"), e.value, e.reason)
        };
        let xian = |c: &Xian2015Config| self.xian_params(c);
        let law = self.controller.law.build(xian, bad)?;
        if self.reference.trajectory.is_none() || law.is_pose() {
            return Ok(law);
        }
        // On a trajectory an attitude law flies inside the output-feedback position loop.
        let p = self.controller.position_or_default(self.nominal_mass_kg());
        law.in_position_loop(p).map_err(|e| {
            ConfigError::invalid(
                format!("controller.position.{}", e.field),
                e.value,
                e.reason,
            )
        })
    }

    /// The mass the default gains are placed on: the named vehicle's (the plant's own mass may be
    /// a campaign's draw), else the paper's 2 kg.
    pub fn nominal_mass_kg(&self) -> f64 {
        self.vehicle
            .as_ref()
            .and_then(|v| v.resolve().ok())
            .map_or(crate::config::tuned::MASS_KG, |v| v.mass_kg)
    }

    /// The parameters of the paper's controller from its config.
    pub fn xian_params(&self, c: &Xian2015Config) -> Result<Xian2015Params<f64>, ConfigError> {
        let vbar = match c.vbar {
            VbarConfig::Xian2015 => xian2015_vbar()?,
            VbarConfig::Random { range } => {
                // Checked here too: this is called before validation (random_range panics on
                // an interval whose width overflows).
                if !(range > 0.0 && range <= 1e6) {
                    return Err(ConfigError::invalid(
                        "controller.vbar.range",
                        range,
                        "must lie in (0, 1e6]",
                    ));
                }
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
                SMatrix::from_fn(|_, _| rng.random_range(-range..=range))
            }
        };
        Ok(Xian2015Params {
            k1: Vector3::from(c.k1),
            k2: c.k2,
            k1z_n: c.k1z_n,
            k2z: c.k2z,
            nn_update_gain: SVector::from(c.nn_update_gain),
            eps1: c.eps1,
            eps2: c.eps2,
            vbar,
            gravity_ff_n: c.mass_estimate_kg * NOMINAL_G_M_S2,
            attitude_filter_init: c.attitude_filter_init,
            nn_enabled: c.nn_enabled,
            attitude_switch: c.attitude_switch,
            altitude_switch: c.altitude_switch,
            guards: Guards {
                e0_min: c.guard_e0_min,
                tilt_min: c.guard_tilt_min,
            },
            torque_scale: Vector3::from(c.torque_scale),
            force_scale: c.force_scale,
        })
    }

    /// Validates and builds the simulation.
    ///
    /// ```
    /// use quadctl_sim::runner::NoObserver;
    /// use quadctl_sim::{ConfigError, presets};
    ///
    /// // The paper's scenario, cut to 0.2 s (2000 RK4 steps of 1e-4 s).
    /// let set = ["sim.t_final_s=0.2".to_string(), "metrics.steady_window_s=[0.1,0.2]".to_string()];
    /// let sim = presets::load("xian2015", &set)?.build()?;
    /// let outcome = sim.run(&mut NoObserver);
    /// assert!(outcome.error.is_none(), "{:?}", outcome.error);
    /// assert_eq!(outcome.steps, 2000);
    /// assert!((outcome.t_end_s - 0.2).abs() < 1e-12);
    ///
    /// // An initial attitude 180° from q_d(0) is rejected before t = 0.
    /// let err = presets::load("xian2015", &["initial.q=[0.0,1.0,0.0,0.0]".to_string()])?
    ///     .build()
    ///     .unwrap_err();
    /// assert!(matches!(err, ConfigError::InitialState { .. }), "{err}");
    /// # Ok::<(), ConfigError>(())
    /// ```
    pub fn build(&self) -> Result<Simulation, ConfigError> {
        let controller = self.validated_law()?;
        let p = &self.plant;
        let mixer = QuadMixer::with_layout(p.rotor_layout, p.arm_m, p.yaw_coeff_m)
            .map_err(|e| ConfigError::invalid(format!("plant.{}", e.field), e.value, e.reason))?;
        let q0 = Quat::from_array(self.initial.q)
            .normalized()
            .expect("validated");
        let c = &self.controller;
        Ok(SimulationParts {
            plant: Plant {
                params: PlantParams {
                    mass_kg: p.mass_kg,
                    inertia_kg_m2: Vector3::from(p.inertia_kg_m2),
                    kz_n_s_per_m: p.kz_n_s_per_m,
                    gravity_m_s2: p.gravity_m_s2,
                    damping_g: p.damping_g,
                    damping_sign: p.damping_sign,
                    model: p.model,
                },
            },
            controller,
            mixer,
            actuators: Actuators {
                mixer,
                limits: self.rotor_limits()?,
                policy: self.actuators.saturation,
                time_constant_s: self.actuators.motor_time_constant_s,
            },
            mode: match c.timing {
                Timing::Continuous => Mode::Continuous,
                Timing::Sampled { rate_hz } => Mode::Sampled {
                    steps_per_tick: steps_per_period(rate_hz, self.sim.step_s).round() as u64,
                },
            },
            sensors: self.sensors,
            seed: self.seed,
            attitude_ref: self.reference.attitude,
            altitude_ref: self.reference.altitude,
            trajectory: match &self.reference.trajectory {
                Some(t) => Some(std::sync::Arc::new(t.build("reference")?)),
                None => None,
            },
            disturbances: self.disturbance,
            initial: PlantState {
                q: q0,
                omega_rad_s: Vector3::from(self.initial.omega_rad_s),
                z_m: self.initial.z_m,
                zdot_m_s: self.initial.zdot_m_s,
                xy_m: self.initial.xy_m,
                xy_dot_m_s: [0.0; 2],
            },
            step: StepParams {
                step_s: self.sim.step_s,
                t_final_s: self.sim.t_final_s,
                norm_drift_tol: self.sim.norm_drift_tol,
            },
        }
        .into())
    }

    /// The rotor limits of `actuators.thrust_limits_n`, checked by [`RotorLimits::new`].
    pub(super) fn rotor_limits(&self) -> Result<Option<RotorLimits<f64>>, ConfigError> {
        self.actuators
            .thrust_limits_n
            .map(|[lo, hi]| {
                RotorLimits::new(lo, hi).map_err(|e| {
                    let i = if e.field == "f_min_n" { 0 } else { 1 };
                    ConfigError::invalid(
                        format!("actuators.thrust_limits_n[{i}]"),
                        e.value,
                        e.reason,
                    )
                })
            })
            .transpose()
    }

    /// Recorder decimation: steps per recorded sample.
    pub fn record_every(&self) -> u64 {
        steps_per_period(self.sim.record_rate_hz, self.sim.step_s)
            .round()
            .max(1.0) as u64
    }
}
