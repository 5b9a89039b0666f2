//! Validating a scenario: every value checked, the error naming the key, the value and the
//! problem.

use quadctl_core::quat::attitude_error;
use quadctl_core::{AttitudeSingularity, Controller, Quat};

use crate::config::{LawConfig, Scenario, VbarConfig};
use crate::disturbance::Signal;
use crate::error::{ConfigError, InitialGuard};
use crate::law::AnyLaw;
use crate::reference::{AltitudeRef, AttitudeRef, AttitudeReference};

use super::scenario::{NOMINAL_G_M_S2, steps_per_period};
use crate::text::{approx, num};

/// The longest scenario name accepted.
pub const MAX_NAME_CHARS: usize = 200;

impl Scenario {
    /// Checks every value; the error names the field, the value and the problem.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validated_law().map(|_| ())
    }

    /// [`Scenario::validate`], and the law it built to check the gains ([`Scenario::law`]):
    /// [`Scenario::build`] flies that law, so a law is built once.
    pub(super) fn validated_law(&self) -> Result<AnyLaw, ConfigError> {
        // The name heads every message and file of the run: printable and short.
        let n = self.name.chars().count();
        if n > MAX_NAME_CHARS || self.name.chars().any(char::is_control) {
            return Err(ConfigError::invalid(
                "name",
                crate::text::quoted(&self.name.escape_debug().to_string()),
                format!(
                    "a name has at most {MAX_NAME_CHARS} characters and no control characters (this one: {n})"
                ),
            ));
        }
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
        unit_norm("initial.q", &ini.q)?;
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

        // Before the law is built: m̂ g of a mass of 1e308 kg is infinite.
        self.validate_masses()?;
        let (law, e0_min, tilt_min) = self.validate_law()?;
        let e0 = attitude_error(&q0, &self.reference.attitude.q_d0()).w;
        if let Some((e0_min, at)) = e0_min
            && e0.abs() < e0_min
        {
            // A quaternion written scalar last ([x, y, z, w]) lands here from near the identity.
            let [a, b, c, d] = ini.q;
            let reread = Quat::from_array([d, a, b, c])
                .normalized()
                .map(|q| attitude_error(&q, &self.reference.attitude.q_d0()).w.abs());
            let hint = if d.abs() > a.abs().max(b.abs()).max(c.abs())
                && reread.is_some_and(|e| e >= e0_min)
            {
                format!(
                    "; quaternions are scalar first, [w, x, y, z]: if [{a}, {b}, {c}, {d}] is [x, y, z, w], write [{d}, {a}, {b}, {c}]"
                )
            } else {
                String::new()
            };
            return Err(ConfigError::initial(
                InitialGuard::AttitudeBarrier,
                ini.q,
                format!(
                    "initial attitude error e0(0) = {e0:.3e} is (near) 180°: the {at} is singular there (|e0(0)| must exceed {e0_min}){hint}"
                ),
            ));
        }
        let tilt = q0.tilt_factor();
        if tilt < tilt_min {
            return Err(ConfigError::initial(
                InitialGuard::TiltSingular,
                ini.q,
                format!(
                    "initial tilt factor cosθcosφ = {tilt:.3} below guard {} (67)",
                    num(tilt_min)
                ),
            ));
        }

        self.validate_sim()?;
        self.validate_scale()?;
        self.validate_realism()?;
        self.validate_metrics()?;
        Ok(law)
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
                        approx(1.0 / rate_hz)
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
                        num(j[i]),
                        (i + 1) % 3 + 1,
                        (i + 2) % 3 + 1,
                        num(a + b)
                    ),
                ));
            }
        }
        nonneg("plant.kz_n_s_per_m", p.kz_n_s_per_m)?;
        pos("plant.gravity_m_s2", p.gravity_m_s2)?;
        if !(p.mass_kg * p.gravity_m_s2 * 1e3).is_finite() {
            return Err(ConfigError::invalid(
                "plant.gravity_m_s2",
                p.gravity_m_s2,
                format!(
                    "too large: the weight m·g with plant.mass_kg = {} and the thrust that holds it overflow f64",
                    num(p.mass_kg)
                ),
            ));
        }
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
                format!("must not exceed sim.t_final_s = {}", num(s.t_final_s)),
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
                    num(s.step_s)
                ),
            ));
        }
        // The run takes whole steps: a horizon between two would be rounded without a word.
        let n = s.t_final_s / s.step_s;
        if (n - n.round()).abs() > 1e-6_f64.max(n * 1e-12) {
            return Err(ConfigError::invalid(
                "sim.t_final_s",
                s.t_final_s,
                format!(
                    "is {} steps of sim.step_s = {} s: give a whole number of steps (e.g. {} or {})",
                    approx(n),
                    num(s.step_s),
                    whole_steps_text(n.floor().max(1.0), s.step_s),
                    whole_steps_text(n.ceil(), s.step_s)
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
                    approx(1.0 / s.step_s)
                ),
            ));
        }
        pos("sim.lowpass_hz", s.lowpass_hz)?;
        if s.lowpass_hz >= 0.5 * s.record_rate_hz {
            return Err(ConfigError::invalid(
                "sim.lowpass_hz",
                s.lowpass_hz,
                format!(
                    "must be below the Nyquist rate {} Hz of sim.record_rate_hz (= {} Hz): lower it with the record rate",
                    num(0.5 * s.record_rate_hz),
                    num(s.record_rate_hz)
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
        if sn.rate_hz > 0.0 && 1.0 / sn.rate_hz >= self.sim.t_final_s {
            // One sample, at t = 0, for the whole run: the law flies blind on it.
            return Err(ConfigError::invalid(
                "sensors.rate_hz",
                sn.rate_hz,
                format!(
                    "samples once (at t = 0) in the whole run of sim.t_final_s = {} s: the law would fly on that one measurement; give a rate above 1/sim.t_final_s",
                    num(self.sim.t_final_s)
                ),
            ));
        }
        nonneg("sensors.attitude_noise_deg", sn.attitude_noise_deg)?;
        nonneg("sensors.attitude_quantum", sn.attitude_quantum)?;
        // A quaternion's components lie in [−1, 1]: a step of 1 or more rounds every one to
        // −1, 0 or 1, which is no measurement (and the quantiser then passes q through).
        if sn.attitude_quantum >= 1.0 {
            return Err(ConfigError::invalid(
                "sensors.attitude_quantum",
                sn.attitude_quantum,
                "must be below 1 (a step of the quaternion's components, which lie in [−1, 1]; 0: none)",
            ));
        }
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
            // A sample is taken at a plant step: at most one per step.
            if sn.rate_hz * self.sim.step_s > 1.0 + 1e-9 {
                return Err(ConfigError::invalid(
                    "sensors.rate_hz",
                    sn.rate_hz,
                    format!(
                        "above the plant step rate 1/sim.step_s = {} Hz: the sensors sample at plant steps, at most one per step",
                        approx(1.0 / self.sim.step_s)
                    ),
                ));
            }
            // Oversampling: each tick averages the n samples taken since the last one.
            let n = sn.rate_hz / rate_hz;
            if (n - n.round()).abs() > 1e-9 * n {
                return Err(ConfigError::invalid(
                    "sensors.rate_hz",
                    sn.rate_hz,
                    format!(
                        "above the controller rate it must be a whole multiple of controller.rate_hz = {} Hz (each tick gets the mean of the n samples since the last); {n:.4} is not whole",
                        num(rate_hz)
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
                        num(self.sim.step_s)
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
        if let Some(rate_hz) = sampled {
            let ticks = (self.sim.t_final_s * rate_hz).floor();
            // A run without one controller tick is the rate's doing, whatever the latency.
            if ticks < 1.0 {
                return Err(ConfigError::invalid(
                    "controller.rate_hz",
                    rate_hz,
                    format!(
                        "the run of sim.t_final_s = {} s has no controller tick at this rate: raise it (or lengthen the run)",
                        num(self.sim.t_final_s)
                    ),
                ));
            }
            if ticks.is_finite() && sn.latency_ticks as f64 >= ticks {
                return Err(ConfigError::invalid(
                    "sensors.latency_ticks",
                    sn.latency_ticks,
                    format!(
                        "the run has {} controller ticks (sim.t_final_s × controller.rate_hz): with this latency the law would never receive a measurement",
                        num(ticks)
                    ),
                ));
            }
        }
        Ok(())
    }

    fn validate_actuators(&self) -> Result<(), ConfigError> {
        let a = &self.actuators;
        self.rotor_limits()?;
        if let Some([lo, hi]) = a.thrust_limits_n {
            // Four rotors must be able to hold the weight (a vehicle file is checked alike):
            // else the run falls, and the guard that stops it is no cause.
            let weight = self.plant.mass_kg * self.plant.gravity_m_s2;
            if 4.0 * lo >= weight || 4.0 * hi <= weight {
                return Err(ConfigError::invalid(
                    "actuators.thrust_limits_n",
                    [lo, hi],
                    format!(
                        "four rotors give {} to {} N: the weight m·g = {} N of plant.mass_kg = {} kg must lie inside",
                        num(4.0 * lo),
                        num(4.0 * hi),
                        approx(weight),
                        num(self.plant.mass_kg)
                    ),
                ));
            }
        }
        nonneg("actuators.motor_time_constant_s", a.motor_time_constant_s)?;
        if a.motor_time_constant_s > 0.0 && a.motor_time_constant_s < self.sim.step_s {
            return Err(ConfigError::invalid(
                "actuators.motor_time_constant_s",
                a.motor_time_constant_s,
                format!(
                    "shorter than sim.step_s = {}: RK4 would be unstable; use 0 for an instantaneous motor",
                    num(self.sim.step_s)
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
                for (i, v) in phase_rad.iter().enumerate() {
                    phase(&format!("reference.attitude.phase_rad[{i}]"), *v)?;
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
    /// the law, its attitude guard (`|e0|` and the term singular at e0 = 0, if the law has one)
    /// and its tilt guard.
    #[allow(clippy::type_complexity)]
    fn validate_law(
        &self,
    ) -> Result<(AnyLaw, Option<(f64, AttitudeSingularity)>, f64), ConfigError> {
        if let LawConfig::Xian2015Ofb(c) = &self.controller.law {
            nonneg("controller.mass_estimate_kg", c.mass_estimate_kg)?;
            // The first layer's weights are drawn from [−range, range]; past 1e6 every tanh of
            // the hidden layer is saturated (and past ~9e307 the interval's width overflows).
            if let VbarConfig::Random { range } = c.vbar
                && !(range > 0.0 && range <= 1e6)
            {
                return Err(ConfigError::invalid(
                    "controller.vbar.range",
                    range,
                    "must lie in (0, 1e6]",
                ));
            }
        }
        // The |e0| guard applies to the laws that declare a singularity at e0 = 0.
        let law = self.law()?;
        let at = law.runner_guards().e0_sign_flip;
        if self.reference.trajectory.is_some() {
            // On a trajectory q_d is the flat map's, taken in the hemisphere of q (e0 ≥ 0), and
            // the loop's own guards check its first evaluation at t = 0.
            return Ok((law, None, f64::NEG_INFINITY));
        }
        let (e0_min, tilt_min) = self.controller.law.guards();
        Ok((law, at.zip(e0_min).map(|(a, e)| (e, a)), tilt_min))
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
                let tr = t.build("reference")?;
                if let (crate::trajectory::TrajectoryRef::Csv { .. }, Some([a, b])) =
                    (t, tr.knot_span_s())
                    && (b < 0.0 || a > self.sim.t_final_s)
                {
                    // Times of another clock (Unix seconds, a log from t = 100 s): the run would
                    // hold one end row throughout, a hover.
                    return Err(ConfigError::invalid(
                        "reference.path",
                        a,
                        format!(
                            "the CSV's times run from {} to {} s, outside the run (0 … {} s): the reference would hold its {} row throughout; give times from 0 (subtract the first)",
                            num(a),
                            num(b),
                            num(self.sim.t_final_s),
                            if b < 0.0 { "last" } else { "first" }
                        ),
                    ));
                }
                self.validate_trajectory_scale(&tr)
            }
        }
    }
}

/// `k` steps of `step` s as the shortest decimal that is still `k` whole steps (`9.9999` for
/// 33333 steps of 3e-4 s, where the product prints `9.999900000000002`).
fn whole_steps_text(k: f64, step: f64) -> String {
    (1..=17)
        .filter_map(|sig| format!("{:.*e}", sig - 1, k * step).parse::<f64>().ok())
        .find(|v| (v / step - k).abs() <= 1e-6_f64.max(k * 1e-12))
        .map_or_else(|| num(k * step), num)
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

/// How far from 1 the norm of a quaternion written in a scenario may be: the rounding of typed
/// digits (the paper's q(0) of (88) has norm 0.99994), which R13 normalises away. Beyond it,
/// `[2, 0, 0, 0]` or `[1, 1, 0, 0]` (a 90° turn once normalised) is a mistake, not rounding.
const UNIT_NORM_TOL: f64 = 0.01;

/// Refuses a quaternion whose norm is off 1 by more than [`UNIT_NORM_TOL`].
fn unit_norm(field: &str, q: &[f64; 4]) -> Result<(), ConfigError> {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (n - 1.0).abs() > UNIT_NORM_TOL {
        return Err(ConfigError::invalid(
            field,
            q,
            format!(
                "has norm {} (not 1): quadctl normalises only the rounding of typed digits (within 1 %); write a unit quaternion, scalar first [w, x, y, z]",
                approx(n)
            ),
        ));
    }
    Ok(())
}

fn check_quat(field: &str, q: &[f64; 4]) -> Result<(), ConfigError> {
    if q.iter().all(|v| v.is_finite()) && Quat::from_array(*q).normalized().is_some() {
        unit_norm(field, q)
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
        .try_for_each(|(k, v)| fin(&format!("{field}.{k}"), v))
        .and_then(|()| phase(&format!("{field}.phase_rad"), phase_rad)),
    }
}

/// A phase beyond [`crate::trajectory::YAW_BOUND_RAD`]: `f t + φ` keeps less than 1e-10 rad of
/// `f t`, so a sinusoid of it is flown as a constant.
fn phase(field: &str, v: f64) -> Result<(), ConfigError> {
    require(
        field,
        v,
        v.abs() <= crate::trajectory::YAW_BOUND_RAD,
        "beyond ±1e6 rad, where f·t + φ keeps less than 1e-10 rad of f·t (the sinusoid would be flown as a constant): give the phase modulo 2π",
    )
}
