//! Reading, overriding, validating and building scenarios.

use nalgebra::{SMatrix, SVector, Vector3};
use quadctl_core::ofb::{Guards, NN_HIDDEN, NN_INPUTS, Xian2015Ofb, Xian2015Params};
use quadctl_core::quat::attitude_error;
use quadctl_core::{AttitudeSingularity, Controller, QuadMixer, Quat, RotorLimits};
use rand::{RngExt, SeedableRng};

use crate::actuators::Actuators;
use crate::config::{LawConfig, Scenario, Timing, VbarConfig, Xian2015Config};
use crate::disturbance::Signal;
use crate::error::{ConfigError, InitialGuard};
use crate::keypath::Override;
use crate::law::AnyLaw;
use crate::plant::{Plant, PlantParams, PlantState};
use crate::reference::{AltitudeRef, AttitudeRef, AttitudeReference};
use crate::runner::{Mode, Simulation, SimulationParts, StepParams};
use quadctl_core::baseline::geometric::GeometricSo3;
use quadctl_core::baseline::pd::PdFullState;
use quadctl_core::baseline::px4::Px4Cascade;
use quadctl_core::baseline::rise::RiseFullState;
use quadctl_core::baseline::se3::LeeSe3;
use quadctl_core::position::PositionLoop;

/// The nominal gravity the controller's feed-forward `m̂ g` uses (m/s²).
pub use quadctl_core::defaults::NOMINAL_G_M_S2;

/// The `V̄` the presets use (R6), embedded from `presets/data/xian2015_vbar.csv`.
pub const XIAN2015_VBAR_CSV: &str = include_str!("../../presets/data/xian2015_vbar.csv");

/// Parses an 11×10 `V̄` from CSV text (row i = NN input i).
pub fn parse_vbar(csv: &str) -> Result<SMatrix<f64, NN_INPUTS, NN_HIDDEN>, ConfigError> {
    let mut m = SMatrix::<f64, NN_INPUTS, NN_HIDDEN>::zeros();
    let rows: Vec<&str> = csv
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    if rows.len() != NN_INPUTS {
        return Err(ConfigError::invalid(
            "controller.vbar",
            rows.len(),
            format!("V̄ needs {NN_INPUTS} rows"),
        ));
    }
    for (i, line) in rows.iter().enumerate() {
        let vals: Vec<&str> = line.split(',').collect();
        if vals.len() != NN_HIDDEN {
            return Err(ConfigError::invalid(
                format!("controller.vbar row {}", i + 1),
                vals.len(),
                format!("V̄ needs {NN_HIDDEN} columns"),
            ));
        }
        for (j, v) in vals.iter().enumerate() {
            m[(i, j)] = v.trim().parse::<f64>().map_err(|e| {
                ConfigError::invalid(format!("controller.vbar[{i}][{j}]"), v, e.to_string())
            })?;
        }
    }
    Ok(m)
}

/// The shipped `V̄`, parsed once.
fn xian2015_vbar() -> Result<SMatrix<f64, NN_INPUTS, NN_HIDDEN>, ConfigError> {
    type Vbar = SMatrix<f64, NN_INPUTS, NN_HIDDEN>;
    static VBAR: std::sync::OnceLock<Result<Vbar, ConfigError>> = std::sync::OnceLock::new();
    VBAR.get_or_init(|| parse_vbar(XIAN2015_VBAR_CSV)).clone()
}

impl Scenario {
    /// Parses TOML text, then applies `--set key=value` overrides (dotted keys, TOML values; a
    /// value that is not valid TOML is taken as a string).
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let table = parse_table(text)?;
        Self::from_table_with(&table, &Override::parse_all(overrides)?)
    }

    /// A copy of a parsed table with typed overrides applied, deserialised (campaigns parse their
    /// base once and apply each run's draws to a copy).
    pub fn from_table_with(
        base: &toml::Table,
        overrides: &[Override],
    ) -> Result<Self, ConfigError> {
        let mut table = base.clone();
        for o in overrides {
            o.apply(&mut table)?;
        }
        fill_from_vehicle(&mut table)?;
        // The `[controller]` table is read in two steps (its `kind` first): its own typed error
        // carries the inner path, which serde's reports only as `controller`, so keep the table
        // (only it, not the whole scenario) to take that error from.
        let doc = toml::Value::Table(table);
        let e = match serde_path_to_error::deserialize(doc.clone()) {
            Ok(s) => return Ok(s),
            Err(e) => e,
        };
        let path = e.path().to_string();
        if path == "controller"
            && let Some(c) = doc.get("controller").cloned()
            && let Err(inner) = crate::config::ControllerConfig::from_value(c)
        {
            return Err(inner);
        }
        let message = e.into_inner().message().trim().to_string();
        // An empty file, or whole tables missing: said as such, before any field inside them.
        if let toml::Value::Table(t) = &doc
            && let Some(err) = crate::config::diagnose::missing_tables(
                t,
                &crate::config::diagnose::SCENARIO_REQUIRED,
                "scenario",
            )
        {
            return Err(err);
        }
        Err(crate::config::diagnose::at(&path, &message, Some(&doc)))
    }

    /// Parses a scenario from TOML text (no overrides, values unchecked: see
    /// [`Scenario::validate`]).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        Self::from_toml_with(text, &[])
    }

    /// The scenario as TOML (the exact config a run used).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scenario always serialises")
    }

    /// Checks every value; the error names the field, the value and the problem.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_plant()?;

        let ini = &self.initial;
        for (i, v) in ini.q.iter().enumerate() {
            fin(&format!("initial.q[{i}]"), *v)?;
        }
        // A norm that overflows is not a zero norm: say which.
        if ini.q.iter().map(|v| v * v).sum::<f64>().is_infinite() {
            return Err(ConfigError::initial(
                InitialGuard::NotAnAttitude,
                ini.q,
                "its norm overflows f64 (|q|² > 1.8e308): write a unit quaternion, scalar first",
            ));
        }
        let q0 = Quat::from_array(ini.q).normalized().ok_or_else(|| {
            ConfigError::initial(
                InitialGuard::NotAnAttitude,
                ini.q,
                "zero norm: not an attitude",
            )
        })?;
        for (i, v) in ini.omega_rad_s.iter().enumerate() {
            fin(&format!("initial.omega_rad_s[{i}]"), *v)?;
        }
        fin("initial.z_m", ini.z_m)?;
        fin("initial.zdot_m_s", ini.zdot_m_s)?;

        self.validate_reference()?;
        self.validate_trajectory()?;
        for (i, s) in self.disturbance.torque_nm.iter().enumerate() {
            validate_signal(&format!("disturbance.torque_nm[{i}]"), s)?;
        }
        validate_signal("disturbance.force_z_n", &self.disturbance.force_z_n)?;

        let (e0_min, tilt_min) = self.validate_law()?;
        let e0 = attitude_error(&q0, &self.reference.attitude.q_d0()).w;
        if let Some((e0_min, at)) = e0_min
            && e0.abs() < e0_min
        {
            return Err(ConfigError::initial(
                InitialGuard::AttitudeBarrier,
                ini.q,
                format!(
                    "initial attitude error e0(0) = {e0:.3e} is (near) 180°: the {at} is singular there (|e0(0)| must exceed {e0_min})"
                ),
            ));
        }
        let tilt = q0.tilt_factor();
        if tilt < tilt_min {
            return Err(ConfigError::initial(
                InitialGuard::TiltSingular,
                ini.q,
                format!("initial tilt factor cosθcosφ = {tilt:.3} below guard {tilt_min} (67)"),
            ));
        }

        self.validate_sim()?;
        self.validate_realism()?;
        self.validate_metrics()
    }

    /// Sampled-data mode, switching options, sensors and actuators.
    fn validate_realism(&self) -> Result<(), ConfigError> {
        let c = &self.controller;
        // φ of the switching elements is checked by the law's constructor (validate_law).
        let sampled = c.timing.rate_hz();
        if let Some(rate_hz) = sampled {
            if !(rate_hz > 0.0 && rate_hz.is_finite()) {
                return Err(ConfigError::invalid(
                    "controller.rate_hz",
                    rate_hz,
                    "must be positive and finite in sampled mode",
                ));
            }
            if !is_whole_steps(steps_per_period(rate_hz, self.sim.step_s)) {
                return Err(ConfigError::invalid(
                    "sim.step_s",
                    self.sim.step_s,
                    format!(
                        "the plant step must divide the controller period 1/controller.rate_hz = {} s into whole steps",
                        1.0 / rate_hz
                    ),
                ));
            }
        }
        self.validate_sensors(sampled)?;
        self.validate_actuators()
    }

    fn validate_plant(&self) -> Result<(), ConfigError> {
        let p = &self.plant;
        pos("plant.mass_kg", p.mass_kg)?;
        // The weight and the thrusts that hold it must be numbers: a mass of 1e308 kg would stop
        // the run at its first step with a non-finite measurement that names nothing.
        if !(p.mass_kg * NOMINAL_G_M_S2 * 1e3).is_finite() {
            return Err(ConfigError::invalid(
                "plant.mass_kg",
                p.mass_kg,
                format!(
                    "too large: the weight m·g = {:.3e} N and the thrust that holds it overflow f64",
                    p.mass_kg * NOMINAL_G_M_S2
                ),
            ));
        }
        for (i, v) in p.inertia_kg_m2.iter().enumerate() {
            pos(&format!("plant.inertia_kg_m2[{i}]"), *v)?;
        }
        // Principal moments of a rigid body: J_i = ∫(r² − r_i²) dm ≤ J_j + J_k = ∫(r² + r_i²) dm.
        // Equality is a flat plate; the relative slack 1e-12 admits it after rounding.
        let j = p.inertia_kg_m2;
        for i in 0..3 {
            let (a, b) = (j[(i + 1) % 3], j[(i + 2) % 3]);
            if j[i] > (a + b) * (1.0 + 1e-12) {
                return Err(ConfigError::invalid(
                    "plant.inertia_kg_m2",
                    j,
                    format!(
                        "no rigid body has these principal moments: J{} = {} exceeds J{} + J{} = {} (triangle inequality J_i ≤ J_j + J_k)",
                        i + 1,
                        j[i],
                        (i + 1) % 3 + 1,
                        (i + 2) % 3 + 1,
                        a + b
                    ),
                ));
            }
        }
        nonneg("plant.kz_n_s_per_m", p.kz_n_s_per_m)?;
        pos("plant.gravity_m_s2", p.gravity_m_s2)?;
        for (i, v) in p.damping_g.iter().enumerate() {
            nonneg(&format!("plant.damping_g[{i}]"), *v)?;
        }
        pos("plant.arm_m", p.arm_m)?;
        pos("plant.yaw_coeff_m", p.yaw_coeff_m)?;
        Ok(())
    }

    fn validate_sim(&self) -> Result<(), ConfigError> {
        let s = &self.sim;
        pos("sim.step_s", s.step_s)?;
        pos("sim.t_final_s", s.t_final_s)?;
        if s.step_s > s.t_final_s {
            return Err(ConfigError::invalid(
                "sim.step_s",
                s.step_s,
                format!("must not exceed sim.t_final_s = {}", s.t_final_s),
            ));
        }
        if s.t_final_s / s.step_s > 1e9 {
            // Name the horizon (what was usually raised) and the step it is divided by.
            return Err(ConfigError::invalid(
                "sim.t_final_s",
                s.t_final_s,
                format!(
                    "{:.3e} steps of sim.step_s = {} s, more than the 1e9 a run may take: shorten sim.t_final_s or lengthen sim.step_s",
                    s.t_final_s / s.step_s,
                    s.step_s
                ),
            ));
        }
        pos("sim.record_rate_hz", s.record_rate_hz)?;
        if !is_whole_steps(steps_per_period(s.record_rate_hz, s.step_s)) {
            return Err(ConfigError::invalid(
                "sim.record_rate_hz",
                s.record_rate_hz,
                format!(
                    "must divide 1/step_s = {} Hz into whole steps",
                    1.0 / s.step_s
                ),
            ));
        }
        pos("sim.lowpass_hz", s.lowpass_hz)?;
        if s.lowpass_hz >= 0.5 * s.record_rate_hz {
            return Err(ConfigError::invalid(
                "sim.lowpass_hz",
                s.lowpass_hz,
                format!(
                    "must be below the Nyquist rate {} Hz of sim.record_rate_hz",
                    0.5 * s.record_rate_hz
                ),
            ));
        }
        pos("sim.norm_drift_tol", s.norm_drift_tol)?;
        Ok(())
    }

    fn validate_metrics(&self) -> Result<(), ConfigError> {
        let m = &self.metrics;
        let [a, b] = m.steady_window_s;
        if !(a.is_finite() && b.is_finite() && a >= 0.0 && a < b) {
            return Err(ConfigError::invalid(
                "metrics.steady_window_s",
                m.steady_window_s,
                "must be [start, end] with 0 ≤ start < end",
            ));
        }
        nonneg("metrics.settle_after_s", m.settle_after_s)?;
        nonneg("metrics.omega_after_s", m.omega_after_s)?;
        Ok(())
    }

    /// Sensor rates, noise and latency; `sampled` is the controller rate of a sampled controller.
    fn validate_sensors(&self, sampled: Option<f64>) -> Result<(), ConfigError> {
        let sn = &self.sensors;
        nonneg("sensors.rate_hz", sn.rate_hz)?;
        nonneg("sensors.attitude_noise_deg", sn.attitude_noise_deg)?;
        nonneg("sensors.attitude_quantum", sn.attitude_quantum)?;
        nonneg("sensors.altitude_noise_m", sn.altitude_noise_m)?;
        nonneg("sensors.altitude_quantum_m", sn.altitude_quantum_m)?;
        for (i, v) in sn.attitude_bias_deg.iter().enumerate() {
            if !v.is_finite() {
                return Err(ConfigError::invalid(
                    format!("sensors.attitude_bias_deg[{i}]"),
                    v,
                    "must be finite",
                ));
            }
        }
        if !sn.altitude_bias_m.is_finite() {
            return Err(ConfigError::invalid(
                "sensors.altitude_bias_m",
                sn.altitude_bias_m,
                "must be finite",
            ));
        }
        if sampled.is_none() && sn.rate_hz > 0.0 {
            return Err(ConfigError::invalid(
                "sensors.rate_hz",
                sn.rate_hz,
                "a sensor rate needs controller.mode = \"sampled\"",
            ));
        }
        if let Some(rate_hz) = sampled
            && sn.rate_hz > rate_hz * (1.0 + 1e-9)
        {
            // Oversampling: each tick averages the n samples taken since the last one.
            let n = sn.rate_hz / rate_hz;
            if (n - n.round()).abs() > 1e-9 * n {
                return Err(ConfigError::invalid(
                    "sensors.rate_hz",
                    sn.rate_hz,
                    format!(
                        "above the controller rate it must be a whole multiple of controller.rate_hz = {} Hz (each tick gets the mean of the n samples since the last); {n:.4} is not whole",
                        rate_hz
                    ),
                ));
            }
            let steps = steps_per_period(rate_hz, self.sim.step_s).round() as u64;
            let n = n.round() as u64;
            if !steps.is_multiple_of(n) {
                return Err(ConfigError::invalid(
                    "sensors.rate_hz",
                    sn.rate_hz,
                    format!(
                        "the sensor period must be whole plant steps: the {steps} steps of sim.step_s = {} s per controller tick do not split into {n} samples",
                        self.sim.step_s
                    ),
                ));
            }
        }
        if sampled.is_none() && sn.latency_ticks > 0 {
            return Err(ConfigError::invalid(
                "sensors.latency_ticks",
                sn.latency_ticks,
                "latency in controller ticks needs controller.mode = \"sampled\"",
            ));
        }
        Ok(())
    }

    fn validate_actuators(&self) -> Result<(), ConfigError> {
        let a = &self.actuators;
        self.rotor_limits()?;
        nonneg("actuators.motor_time_constant_s", a.motor_time_constant_s)?;
        if a.motor_time_constant_s > 0.0 && a.motor_time_constant_s < self.sim.step_s {
            return Err(ConfigError::invalid(
                "actuators.motor_time_constant_s",
                a.motor_time_constant_s,
                format!(
                    "shorter than sim.step_s = {}: RK4 would be unstable; use 0 for an instantaneous motor",
                    self.sim.step_s
                ),
            ));
        }
        for (i, v) in self.initial.xy_m.iter().enumerate() {
            if !v.is_finite() {
                return Err(ConfigError::invalid(
                    format!("initial.xy_m[{i}]"),
                    v,
                    "must be finite",
                ));
            }
        }
        Ok(())
    }

    fn validate_reference(&self) -> Result<(), ConfigError> {
        match &self.reference.attitude {
            AttitudeRef::SinusoidRate {
                amplitude_rad_s,
                freq_rad_s,
                phase_rad,
                q_d0,
            } => {
                for v in amplitude_rad_s.iter().chain(phase_rad).chain([freq_rad_s]) {
                    if !v.is_finite() {
                        return Err(ConfigError::invalid(
                            "reference.attitude",
                            *v,
                            "amplitude, frequency and phase must be finite",
                        ));
                    }
                }
                check_quat("reference.attitude.q_d0", q_d0)?;
            }
            AttitudeRef::Hold { q_d } => check_quat("reference.attitude.q_d", q_d)?,
        }
        match self.reference.altitude {
            AltitudeRef::Xian2015 {
                a1_m,
                a2_m,
                rise_time_s,
                omega_r_s,
            } => {
                for (f, v) in [
                    ("reference.altitude.a1_m", a1_m),
                    ("reference.altitude.a2_m", a2_m),
                ] {
                    if !v.is_finite() {
                        return Err(ConfigError::invalid(f, v, "must be finite"));
                    }
                }
                for (f, v) in [
                    ("reference.altitude.rise_time_s", rise_time_s),
                    ("reference.altitude.omega_r_s", omega_r_s),
                ] {
                    if !(v > 0.0 && v.is_finite()) {
                        return Err(ConfigError::invalid(f, v, "must be positive and finite"));
                    }
                }
            }
            AltitudeRef::Constant { z_m } => {
                if !z_m.is_finite() {
                    return Err(ConfigError::invalid(
                        "reference.altitude.z_m",
                        z_m,
                        "must be finite",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the law's gains (through the core constructors, which name the field) and returns
    /// its attitude guard (`|e0|` and the term singular at e0 = 0, if the law has one) and its
    /// tilt guard.
    #[allow(clippy::type_complexity)]
    fn validate_law(&self) -> Result<(Option<(f64, AttitudeSingularity)>, f64), ConfigError> {
        if let LawConfig::Xian2015Ofb(c) = &self.controller.law {
            nonneg("controller.mass_estimate_kg", c.mass_estimate_kg)?;
            if let VbarConfig::Random { range } = c.vbar
                && !(range > 0.0 && range.is_finite())
            {
                return Err(ConfigError::invalid(
                    "controller.vbar.range",
                    range,
                    "must be positive and finite",
                ));
            }
        }
        // The |e0| guard applies to the laws that declare a singularity at e0 = 0.
        let at = self.law()?.runner_guards().e0_sign_flip;
        if self.reference.trajectory.is_some() {
            // On a trajectory q_d is the flat map's, taken in the hemisphere of q (e0 ≥ 0), and
            // the loop's own guards check its first evaluation at t = 0.
            return Ok((None, f64::NEG_INFINITY));
        }
        Ok(match &self.controller.law {
            LawConfig::Xian2015Ofb(c) => (at.map(|a| (c.guard_e0_min, a)), c.guard_tilt_min),
            LawConfig::RiseFullstate(c) => (at.map(|a| (c.guard_e0_min, a)), c.guard_tilt_min),
            LawConfig::PdFullState(c) => (None, c.guard_tilt_min),
            LawConfig::GeometricSo3(c) => (None, c.guard_tilt_min),
            // Only on a trajectory (`law` rejects them otherwise).
            LawConfig::LeeSe3(_) | LawConfig::Px4Cascade(_) => (None, f64::NEG_INFINITY),
        })
    }

    /// A trajectory reference: the 6-DOF plant, and `[controller.position]` only with one.
    fn validate_trajectory(&self) -> Result<(), ConfigError> {
        let law = &self.controller.law;
        match &self.reference.trajectory {
            None => {
                if law.spec().needs_trajectory {
                    return Err(ConfigError::invalid(
                        "controller.kind",
                        law.kind(),
                        "a full-pose law tracks a position trajectory: set [reference] kind = \"hover\", \"step\", \"circle\", \"lemniscate\", \"min-snap\" or \"csv\"",
                    ));
                }
                if self.controller.position.is_some() {
                    return Err(ConfigError::invalid(
                        "controller.position",
                        "(table)",
                        "the position loop needs a position trajectory ([reference] kind = …)",
                    ));
                }
                Ok(())
            }
            Some(t) => {
                if law.spec().needs_trajectory && self.controller.position.is_some() {
                    return Err(ConfigError::invalid(
                        "controller.position",
                        "(table)",
                        format!(
                            "the position loop's gains are for an attitude law; `{}` has its own",
                            law.kind()
                        ),
                    ));
                }
                if self.plant.model != crate::plant::PlantModel::SixDof {
                    return Err(ConfigError::invalid(
                        "plant.model",
                        "altitude",
                        "a position trajectory needs plant.model = \"six-dof\" (the altitude plant has no x, y)",
                    ));
                }
                t.build("reference").map(|_| ())
            }
        }
    }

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
        let law = match &self.controller.law {
            LawConfig::Xian2015Ofb(c) => {
                AnyLaw::Xian2015Ofb(Xian2015Ofb::new(self.xian_params(c)?).map_err(bad)?)
            }
            LawConfig::PdFullState(c) => AnyLaw::PdFullState(PdFullState::new(*c).map_err(bad)?),
            LawConfig::GeometricSo3(c) => AnyLaw::GeometricSo3(GeometricSo3::new(*c).map_err(bad)?),
            LawConfig::RiseFullstate(c) => {
                AnyLaw::RiseFullState(RiseFullState::new(*c).map_err(bad)?)
            }
            LawConfig::LeeSe3(c) => AnyLaw::LeeSe3(LeeSe3::new(*c).map_err(bad)?),
            LawConfig::Px4Cascade(c) => AnyLaw::Px4Cascade(Px4Cascade::new(*c).map_err(bad)?),
        };
        if self.reference.trajectory.is_none() || law.is_pose() {
            return Ok(law);
        }
        // On a trajectory an attitude law flies inside the output-feedback position loop.
        let p = self.controller.position_or_default(self.nominal_mass_kg());
        let pos = |e: quadctl_core::ParamError| {
            ConfigError::invalid(
                format!("controller.position.{}", e.field),
                e.value,
                e.reason,
            )
        };
        Ok(match law {
            AnyLaw::Xian2015Ofb(a) => AnyLaw::PositionOfb(PositionLoop::new(p, a).map_err(pos)?),
            AnyLaw::PdFullState(a) => AnyLaw::PositionPd(PositionLoop::new(p, a).map_err(pos)?),
            AnyLaw::GeometricSo3(a) => {
                AnyLaw::PositionGeometric(PositionLoop::new(p, a).map_err(pos)?)
            }
            AnyLaw::RiseFullState(a) => AnyLaw::PositionRise(PositionLoop::new(p, a).map_err(pos)?),
            other => other,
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
        self.validate()?;
        let p = &self.plant;
        let controller = self.law()?;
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
    fn rotor_limits(&self) -> Result<Option<RotorLimits<f64>>, ConfigError> {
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

/// Writes a named or inline `vehicle` into the `[plant]` and `[actuators]` keys the table does
/// not set itself (the scenario's own keys and `--set` win).
fn fill_from_vehicle(table: &mut toml::Table) -> Result<(), ConfigError> {
    let Some(v) = table.get("vehicle") else {
        return Ok(());
    };
    // A table is read as a vehicle, so that an error names its key (`vehicle.mass_kg`).
    let r = match v {
        toml::Value::Table(_) => crate::vehicle::VehicleRef::Inline(Box::new(
            serde_path_to_error::deserialize(v.clone()).map_err(|e| {
                let path = e.path().to_string();
                ConfigError::Parse(format!(
                    "at `vehicle.{path}`: {}",
                    e.into_inner().message().trim()
                ))
            })?,
        )),
        _ => serde_path_to_error::deserialize(v.clone()).map_err(|e| {
            let inner = e.path().to_string();
            let path = if inner == "." {
                "vehicle".to_string()
            } else {
                format!("vehicle.{inner}")
            };
            ConfigError::Parse(format!(
                "at `{path}`: {} (a built-in name, or a [vehicle] table)",
                e.into_inner().message().trim()
            ))
        })?,
    };
    let v = r.resolve()?;
    for (section, key, value) in v.table_defaults() {
        let entry = table
            .entry(section)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(t) = entry else {
            return Err(ConfigError::Parse(format!(
                "at `{section}`: expected a table"
            )));
        };
        if let Some(value) = value
            && !t.contains_key(key)
        {
            t.insert(key.to_string(), value);
        }
    }
    Ok(())
}

/// Plant steps of `step_s` in one period of `rate_hz` (a controller tick, a recorded sample),
/// before rounding: the one place that ratio is taken.
pub fn steps_per_period(rate_hz: f64, step_s: f64) -> f64 {
    1.0 / (rate_hz * step_s)
}

/// Whether [`steps_per_period`] is whole steps: at least one, and integral within 1e-6.
fn is_whole_steps(m: f64) -> bool {
    !(m < 1.0 - 1e-9 || (m - m.round()).abs() > 1e-6 * m.max(1.0))
}

/// `v` of `field`, accepted when `ok`, else rejected for `reason`.
fn require(field: &str, v: f64, ok: bool, reason: &str) -> Result<(), ConfigError> {
    if ok {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, v, reason))
    }
}

fn pos(field: &str, v: f64) -> Result<(), ConfigError> {
    require(
        field,
        v,
        v > 0.0 && v.is_finite(),
        "must be positive and finite",
    )
}

fn nonneg(field: &str, v: f64) -> Result<(), ConfigError> {
    require(
        field,
        v,
        v >= 0.0 && v.is_finite(),
        "must be finite and non-negative",
    )
}

fn fin(field: &str, v: f64) -> Result<(), ConfigError> {
    require(field, v, v.is_finite(), "must be finite")
}

fn check_quat(field: &str, q: &[f64; 4]) -> Result<(), ConfigError> {
    if q.iter().all(|v| v.is_finite()) && Quat::from_array(*q).normalized().is_some() {
        Ok(())
    } else {
        Err(ConfigError::invalid(
            field,
            q,
            "must be a finite, non-zero quaternion",
        ))
    }
}

fn validate_signal(field: &str, s: &Signal) -> Result<(), ConfigError> {
    // Exhaustive on purpose: a new kind of signal must say what it validates.
    match *s {
        Signal::Zero => Ok(()),
        Signal::Sinusoid {
            amplitude,
            freq_rad_s,
            phase_rad,
            offset,
        } => [
            ("amplitude", amplitude),
            ("freq_rad_s", freq_rad_s),
            ("phase_rad", phase_rad),
            ("offset", offset),
        ]
        .into_iter()
        .try_for_each(|(k, v)| fin(&format!("{field}.{k}"), v)),
    }
}

/// Parses scenario TOML text into a table.
pub fn parse_table(text: &str) -> Result<toml::Table, ConfigError> {
    text.parse()
        .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))
}
