//! Values the engine cannot integrate, refused before the run with the key that holds them: an
//! initial state or a reference beyond the divergence bounds at which the engine stops a run,
//! and a drag so stiff for its mass or inertia that RK4's step is unstable. Without these a
//! scenario that validates stops at its first step (exit 2) naming no key.

use crate::error::ConfigError;
use crate::reference::{AltitudeRef, AttitudeRef};
use crate::runner::{DIVERGENCE_OMEGA_RAD_S, DIVERGENCE_POSITION_M, DIVERGENCE_SPEED_M_S};
use crate::text::num;

use super::Scenario;

/// RK4's stability limit on the negative real axis: `|1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1` for
/// `z = −hλ` with `hλ ≤ 2.7853` (the root of that polynomial's modulus = 1, rounded down).
pub const RK4_REAL_LIMIT: f64 = 2.785;

/// The bound on step × rate used for a mode that may be complex (ζ < 1): RK4's stability region
/// holds the half-disk of this radius in the left half-plane (it reaches 2.785 on the real axis
/// and 2.828 on the imaginary one).
pub const RK4_COMPLEX_LIMIT: f64 = 2.5;

/// The smallest altitude quantiser step accepted (m).
pub const MIN_QUANTUM_M: f64 = 1e-9;

/// The heaviest vehicle a law's mass estimate may give (kg).
pub const MAX_MASS_KG: f64 = 1e6;

impl Scenario {
    /// See the module's documentation.
    pub(super) fn validate_scale(&self) -> Result<(), ConfigError> {
        let beyond = |field: String, v: f64, bound: f64, unit: &str| {
            if v.abs() >= bound {
                Err(ConfigError::invalid(
                    field,
                    v,
                    format!(
                        "beyond {bound:.0e} {unit}, the divergence bound at which the engine stops a run: the run could not start"
                    ),
                ))
            } else {
                Ok(())
            }
        };
        let ini = &self.initial;
        beyond("initial.z_m".into(), ini.z_m, DIVERGENCE_POSITION_M, "m")?;
        for (i, v) in ini.xy_m.iter().enumerate() {
            beyond(format!("initial.xy_m[{i}]"), *v, DIVERGENCE_POSITION_M, "m")?;
        }
        beyond(
            "initial.zdot_m_s".into(),
            ini.zdot_m_s,
            DIVERGENCE_SPEED_M_S,
            "m/s",
        )?;
        for (i, v) in ini.omega_rad_s.iter().enumerate() {
            beyond(
                format!("initial.omega_rad_s[{i}]"),
                *v,
                DIVERGENCE_OMEGA_RAD_S,
                "rad/s",
            )?;
        }
        if let AttitudeRef::SinusoidRate {
            amplitude_rad_s, ..
        } = &self.reference.attitude
        {
            // ω_d = A ∘ sin(ft + φ) reaches |A_i|.
            for (i, v) in amplitude_rad_s.iter().enumerate() {
                beyond(
                    format!("reference.attitude.amplitude_rad_s[{i}]"),
                    *v,
                    DIVERGENCE_OMEGA_RAD_S,
                    "rad/s",
                )?;
            }
        }
        match self.reference.altitude {
            // z_d of (84) stays within |a1| + |a2|.
            AltitudeRef::Xian2015 { a1_m, a2_m, .. } => {
                beyond(
                    "reference.altitude.a1_m".into(),
                    a1_m,
                    DIVERGENCE_POSITION_M,
                    "m",
                )?;
                beyond(
                    "reference.altitude.a2_m".into(),
                    a1_m.abs() + a2_m.abs(),
                    DIVERGENCE_POSITION_M,
                    "m (|a1| + |a2|)",
                )?;
            }
            AltitudeRef::Constant { z_m } => beyond(
                "reference.altitude.z_m".into(),
                z_m,
                DIVERGENCE_POSITION_M,
                "m",
            )?,
        }
        // No arm, moment arm or noise longer than any position the engine flies.
        let p = &self.plant;
        for (f, v) in [
            ("plant.arm_m", p.arm_m),
            ("plant.yaw_coeff_m", p.yaw_coeff_m),
        ] {
            beyond(f.into(), v, DIVERGENCE_POSITION_M, "m")?;
        }
        let s = &self.sensors;
        beyond(
            "sensors.altitude_noise_m".into(),
            s.altitude_noise_m,
            DIVERGENCE_POSITION_M,
            "m",
        )?;
        if s.attitude_noise_deg > 180.0 {
            return Err(ConfigError::invalid(
                "sensors.attitude_noise_deg",
                s.attitude_noise_deg,
                "above 180°: no attitude error is larger",
            ));
        }
        for (i, v) in s.attitude_bias_deg.iter().enumerate() {
            if v.abs() > 180.0 {
                return Err(ConfigError::invalid(
                    format!("sensors.attitude_bias_deg[{i}]"),
                    v,
                    "beyond ±180°: no rotation about an axis is larger",
                ));
            }
        }
        beyond(
            "sensors.altitude_bias_m".into(),
            s.altitude_bias_m,
            DIVERGENCE_POSITION_M,
            "m",
        )?;
        // z rounded to a step of q: z/q overflows for a q of 1e-300 and below.
        let q = s.altitude_quantum_m;
        if q != 0.0 && !(MIN_QUANTUM_M..DIVERGENCE_POSITION_M).contains(&q) {
            return Err(ConfigError::invalid(
                "sensors.altitude_quantum_m",
                q,
                format!(
                    "must be 0 (none) or lie in [{}, {}) m",
                    num(MIN_QUANTUM_M),
                    num(DIVERGENCE_POSITION_M)
                ),
            ));
        }
        self.validate_stiffness()?;
        self.validate_command_filter()?;
        self.validate_disturbance_rates()
    }

    /// A sinusoidal disturbance or attitude reference at or above the step's Nyquist rate
    /// `π / sim.step_s` ([`below_nyquist`]), or an altitude reference whose rise or period spans
    /// too few steps, is sampled aliased by the integrator's stages: the run would fly another
    /// signal than the one written.
    fn validate_disturbance_rates(&self) -> Result<(), ConfigError> {
        let h = self.sim.step_s;
        // The keys of `Disturbances::channels`, in its order.
        let keys = [
            "disturbance.torque_nm[0]",
            "disturbance.torque_nm[1]",
            "disturbance.torque_nm[2]",
            "disturbance.force_z_n",
        ];
        for (key, s) in keys.into_iter().zip(self.disturbance.channels()) {
            if let crate::disturbance::Signal::Sinusoid { freq_rad_s, .. } = *s {
                below_nyquist(&format!("{key}.freq_rad_s"), freq_rad_s, h)?;
            }
        }
        // The altitude reference of (90): its rise at π/T_r rad/s and its oscillation at
        // 2π/ω_r rad/s (ω_r a period, R10), sampled the same way.
        if let AltitudeRef::Xian2015 {
            rise_time_s,
            omega_r_s,
            ..
        } = self.reference.altitude
        {
            // Nyquist: more than two plant steps a cycle; the rise is half a cycle.
            for (key, span, what, steps) in [
                (
                    "reference.altitude.rise_time_s",
                    rise_time_s,
                    "the rise (half a cycle)",
                    1.0,
                ),
                (
                    "reference.altitude.omega_r_s",
                    omega_r_s,
                    "the oscillation's period",
                    2.0,
                ),
            ] {
                if span <= steps * h {
                    return Err(ConfigError::invalid(
                        key,
                        span,
                        format!(
                            "{what} must last more than {steps} × sim.step_s = {} s (the Nyquist rate of the plant step): the run would fly it aliased; lengthen it, or shorten sim.step_s",
                            num(steps * h)
                        ),
                    ));
                }
            }
        }
        // The attitude reference's ω_d = A ∘ cos(f t + φ) of (91), sampled the same way.
        if let AttitudeRef::SinusoidRate { freq_rad_s, .. } = self.reference.attitude {
            below_nyquist("reference.attitude.freq_rad_s", freq_rad_s, h)?;
        }
        Ok(())
    }

    /// The laws' mass estimates: no vehicle this engine flies weighs more than [`MAX_MASS_KG`]
    /// (a mass of 1e308 kg overflows `m̂ g` to infinity).
    pub(super) fn validate_masses(&self) -> Result<(), ConfigError> {
        let mut masses = Vec::new();
        if let crate::config::LawConfig::Xian2015Ofb(c) = &self.controller.law {
            masses.push(("controller.mass_estimate_kg", c.mass_estimate_kg));
        }
        if let Some(p) = &self.controller.position {
            masses.push(("controller.position.mass_estimate_kg", p.mass_estimate_kg));
        }
        masses.push(("plant.mass_kg", self.plant.mass_kg));
        for (f, m) in masses {
            if m > MAX_MASS_KG {
                return Err(ConfigError::invalid(
                    f,
                    m,
                    format!(
                        "beyond {} kg: no vehicle the engine flies weighs more",
                        num(MAX_MASS_KG)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The position loop's command filter `F̈_c = ω²(F − F_c) − 2ζω Ḟ_c` has its fastest mode at
    /// `ω(ζ + √(ζ² − 1))` (ω for ζ < 1), integrated with the controller's step (the tick when
    /// sampled, else sim.step_s): RK4 follows it only within its stability region, taken as
    /// step × rate ≤ [`RK4_COMPLEX_LIMIT`].
    fn validate_command_filter(&self) -> Result<(), ConfigError> {
        let Some(p) = &self.controller.position else {
            return Ok(());
        };
        let (w, z) = (p.command_filter_rad_s, p.command_filter_damping);
        // ζ + √(ζ² − 1) as ζ(1 + √(1 − 1/ζ²)), which does not overflow.
        let rate = if z >= 1.0 {
            w * z * (1.0 + (1.0 - 1.0 / (z * z)).sqrt())
        } else {
            w
        };
        let h = match self.controller.timing.rate_hz() {
            Some(hz) => 1.0 / hz,
            None => self.sim.step_s,
        };
        if h * rate > RK4_COMPLEX_LIMIT || rate.is_nan() {
            // The damping's factor ζ + √(ζ² − 1) passes 2 at ζ = 1.25.
            let field = if z > 1.25 {
                "controller.position.command_filter_damping"
            } else {
                "controller.position.command_filter_rad_s"
            };
            let v = if field.ends_with("damping") { z } else { w };
            return Err(ConfigError::invalid(
                field,
                v,
                format!(
                    "the command filter (ω = {} rad/s, ζ = {}) has a mode at {} 1/s, too fast for its step of {} s: RK4 follows it only while step × rate ≤ {RK4_COMPLEX_LIMIT}; lower it, or step faster",
                    num(w),
                    num(z),
                    if rate.is_finite() {
                        num(rate)
                    } else {
                        "beyond 1e308".into()
                    },
                    num(h)
                ),
            ));
        }
        Ok(())
    }

    /// A trajectory that leaves the divergence bounds (a size or a speed no run can follow:
    /// `amplitude_m = 1e308`, `period_s = 1e-300`), found on samples every 1 ms of the run (at
    /// most 10⁵ of them, evenly spaced).
    pub(super) fn validate_trajectory_scale(
        &self,
        tr: &crate::trajectory::Trajectory,
    ) -> Result<(), ConfigError> {
        let t_end = self.sim.t_final_s;
        let n = ((t_end / 1e-3).ceil()).clamp(1.0, 1e5) as usize;
        for i in 0..=n {
            let t = t_end * i as f64 / n as f64;
            let f = tr.at(t);
            // NaN (a reference that is not a number there) counts as beyond.
            let beyond = |x: f64, b: f64| x.is_nan() || x >= b;
            let p = f.p_m.iter().fold(0.0, |a: f64, x| {
                if a.is_nan() || x.is_nan() {
                    f64::NAN
                } else {
                    a.max(x.abs())
                }
            });
            let v = f.v_m_s.norm();
            let (yaw, yaw_rate) = (f.yaw_rad.abs(), f.yaw_rate_rad_s.abs());
            const STOPS: &str = "the divergence bound at which the engine stops a run";
            let (what, value, bound, unit, why) = if beyond(p, DIVERGENCE_POSITION_M) {
                ("a position", p, DIVERGENCE_POSITION_M, "m", STOPS)
            } else if beyond(v, DIVERGENCE_SPEED_M_S) {
                ("a speed", v, DIVERGENCE_SPEED_M_S, "m/s", STOPS)
            } else if beyond(yaw, crate::trajectory::YAW_BOUND_RAD) {
                let why = "where an angle keeps less than 1e-10 rad of its heading";
                ("a yaw", yaw, crate::trajectory::YAW_BOUND_RAD, "rad", why)
            } else if beyond(yaw_rate, DIVERGENCE_OMEGA_RAD_S) {
                let why = "the rate bound at which the engine stops a run";
                ("a yaw rate", yaw_rate, DIVERGENCE_OMEGA_RAD_S, "rad/s", why)
            } else {
                continue;
            };
            return Err(ConfigError::invalid(
                "reference",
                value,
                format!(
                    "the trajectory reaches {what} of {} {unit} at t = {} s, beyond {bound:.0e} {unit}, {why}: check its size and its times",
                    crate::text::num_prec(value, 3),
                    num(t)
                ),
            ));
        }
        Ok(())
    }

    /// The drags of (1): `m z̈ = −k_z ż + …` and `J_i ω̇_i = ∓(g_{2i−1} + g_{2i}|ω_i|) ω_i + …`
    /// (87; the paper's sign adds it, `dissipative` subtracts it) act at the rates `k_z/m` and `(g_{2i−1} + 2 g_{2i} ω_s)/J_i` (the slope of the
    /// damping moment at the rate scale ω_s: the largest of |ω(0)|, the reference's rate
    /// amplitude and 1 rad/s); RK4 with step h follows them only while `h·rate ≤`
    /// [`RK4_REAL_LIMIT`].
    fn validate_stiffness(&self) -> Result<(), ConfigError> {
        let (p, h) = (&self.plant, self.sim.step_s);
        let stiff = |field: String, v: f64, rate: f64, of: String| {
            if h * rate > RK4_REAL_LIMIT {
                Err(ConfigError::invalid(
                    field,
                    v,
                    format!(
                        "with {of} it acts at a rate of {} 1/s, too fast for sim.step_s = {} s: RK4 follows a rate only while step × rate ≤ {RK4_REAL_LIMIT}, its stability limit (here {}); check the value and the mass or inertia, or shorten sim.step_s",
                        num(rate),
                        num(h),
                        num(h * rate)
                    ),
                ))
            } else {
                Ok(())
            }
        };
        stiff(
            "plant.kz_n_s_per_m".into(),
            p.kz_n_s_per_m,
            p.kz_n_s_per_m / p.mass_kg,
            format!("plant.mass_kg = {}", num(p.mass_kg)),
        )?;
        let mut w_s = self
            .initial
            .omega_rad_s
            .iter()
            .fold(1.0f64, |a, w| a.max(w.abs()));
        if let AttitudeRef::SinusoidRate {
            amplitude_rad_s, ..
        } = &self.reference.attitude
        {
            w_s = amplitude_rad_s.iter().fold(w_s, |a, w| a.max(w.abs()));
        }
        for i in 0..3 {
            let (g1, g2) = (p.damping_g[2 * i], p.damping_g[2 * i + 1]);
            let j = p.inertia_kg_m2[i];
            let of = format!("plant.inertia_kg_m2[{i}] = {}", num(j));
            stiff(
                format!("plant.damping_g[{}]", 2 * i),
                g1,
                g1 / j,
                of.clone(),
            )?;
            stiff(
                format!("plant.damping_g[{}]", 2 * i + 1),
                g2,
                (g1 + 2.0 * g2 * w_s) / j,
                format!("{of} at {} rad/s", num(w_s)),
            )?;
        }
        Ok(())
    }
}

/// Refuses a sinusoid's angular frequency `freq_rad_s` (of key `key`) at or above the Nyquist rate
/// `π / h` of the plant step `h`: the integrator's stages would sample it aliased.
fn below_nyquist(key: &str, freq_rad_s: f64, h: f64) -> Result<(), ConfigError> {
    if freq_rad_s.abs() * h >= core::f64::consts::PI {
        return Err(ConfigError::invalid(
            key,
            freq_rad_s,
            format!(
                "at or above the Nyquist rate π / sim.step_s = {} rad/s of the plant step: the run would fly it aliased; lower it, or shorten sim.step_s",
                crate::text::approx(core::f64::consts::PI / h)
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::RK4_REAL_LIMIT;

    #[test]
    fn the_rk4_limit_is_where_its_amplification_reaches_one() {
        let amp = |x: f64| {
            let z = -x;
            (1.0 + z + z * z / 2.0 + z.powi(3) / 6.0 + z.powi(4) / 24.0).abs()
        };
        assert!(amp(RK4_REAL_LIMIT) <= 1.0);
        assert!(amp(RK4_REAL_LIMIT + 1e-3) > 1.0);
        // And every step up to it is stable.
        assert!((1..=1000).all(|k| amp(RK4_REAL_LIMIT * f64::from(k) / 1000.0) <= 1.0));
    }

    /// |1 + z + z²/2 + z³/6 + z⁴/24| ≤ 1 on the left half-disk of radius RK4_COMPLEX_LIMIT, and
    /// not on a slightly larger one (its smallest radius, ≈ 2.6156, is off both axes).
    #[test]
    fn the_complex_limit_lies_inside_rk4s_stability_region() {
        let amp = |r: f64, th: f64| {
            let (x, y) = (r * th.cos(), r * th.sin());
            let mul = |a: (f64, f64), b: (f64, f64)| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
            let (z, mut p, mut s) = ((x, y), (1.0, 0.0), (1.0, 0.0));
            for k in 1..=4 {
                p = mul(p, z);
                p = (p.0 / f64::from(k), p.1 / f64::from(k));
                s = (s.0 + p.0, s.1 + p.1);
            }
            s.0.hypot(s.1)
        };
        let angles = (0..=720).map(|k| core::f64::consts::FRAC_PI_2 * (1.0 + f64::from(k) / 360.0));
        for th in angles.clone() {
            for k in 1..=100 {
                assert!(amp(super::RK4_COMPLEX_LIMIT * f64::from(k) / 100.0, th) <= 1.0 + 1e-12);
            }
        }
        assert!(angles.map(|th| amp(2.62, th)).fold(0.0, f64::max) > 1.0);
    }
}
