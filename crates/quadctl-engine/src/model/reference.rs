//! References: the desired attitude, through its angular velocity and (7), and the desired
//! altitude (90) with errata R9/R10.

use nalgebra::Vector3;
use quadctl_core::Quat;
use serde::{Deserialize, Serialize};

/// A desired attitude trajectory given by its body rate `ω_d(t)`; `q_d` is propagated with the
/// kinematics (7), `q̇_d = ½ B(q_d) ω_d` (erratum R3: not (11)).
pub trait AttitudeReference {
    /// `q_d(0)`.
    fn q_d0(&self) -> Quat<f64>;
    /// `ω_d(t)` (rad/s, desired body frame).
    fn omega_d(&self, t: f64) -> Vector3<f64>;
    /// `ω̇_d(t)` (rad/s²).
    fn omega_d_dot(&self, t: f64) -> Vector3<f64>;
    /// `(ω_d(t), ω̇_d(t))` together; override where they share work.
    fn rates(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        (self.omega_d(t), self.omega_d_dot(t))
    }
}

/// Desired altitude and its first two derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AltitudeSample {
    /// `z_d` (m, up).
    pub z_m: f64,
    /// `ż_d` (m/s).
    pub zdot_m_s: f64,
    /// `z̈_d` (m/s²).
    pub zddot_m_s2: f64,
    /// Third derivative (m/s³), for the gain conditions of `quadctl check`.
    pub zdddot_m_s3: f64,
}

/// A desired altitude trajectory.
pub trait AltitudeReference {
    /// The sample at time `t` (s).
    fn at(&self, t: f64) -> AltitudeSample;
}

/// The attitude references quadctl ships.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AttitudeRef {
    /// `ω_d,i = a_i cos(f t + φ_i)` from `q_d(0)` — (89), (91): a = 0.3 rad/s, f = 1 rad/s.
    SinusoidRate {
        /// `a_i` (rad/s) per body axis. Paper (91): 0.3 each.
        amplitude_rad_s: [f64; 3],
        /// `f` (rad/s). Paper: 1.
        freq_rad_s: f64,
        #[serde(default)]
        /// `φ_i` (rad) per axis; default 0.
        phase_rad: [f64; 3],
        /// `q_d(0)` `[q0, q1, q2, q3]` (normalised before use). Paper (89): identity.
        q_d0: [f64; 4],
    },
    /// A constant attitude (`ω_d ≡ 0`).
    Hold {
        /// The attitude `[q0, q1, q2, q3]` (normalised before use).
        q_d: [f64; 4],
    },
}

impl AttitudeRef {
    fn q0_array(&self) -> [f64; 4] {
        match self {
            AttitudeRef::SinusoidRate { q_d0, .. } => *q_d0,
            AttitudeRef::Hold { q_d } => *q_d,
        }
    }
}

impl AttitudeReference for AttitudeRef {
    fn q_d0(&self) -> Quat<f64> {
        let q = Quat::from_array(self.q0_array());
        q.normalized().unwrap_or(q)
    }
    #[inline]
    fn omega_d(&self, t: f64) -> Vector3<f64> {
        match self {
            AttitudeRef::SinusoidRate {
                amplitude_rad_s: a,
                freq_rad_s: f,
                phase_rad: p,
                ..
            } => Vector3::from_fn(|i, _| a[i] * (f * t + p[i]).cos()),
            AttitudeRef::Hold { .. } => Vector3::zeros(),
        }
    }
    #[inline]
    fn omega_d_dot(&self, t: f64) -> Vector3<f64> {
        match self {
            AttitudeRef::SinusoidRate {
                amplitude_rad_s: a,
                freq_rad_s: f,
                phase_rad: p,
                ..
            } => Vector3::from_fn(|i, _| -a[i] * f * (f * t + p[i]).sin()),
            AttitudeRef::Hold { .. } => Vector3::zeros(),
        }
    }
    #[inline]
    fn rates(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            AttitudeRef::SinusoidRate {
                amplitude_rad_s: a,
                freq_rad_s: f,
                phase_rad: p,
                ..
            } => {
                // Axes with the same phase (all three in (89)) share one sin_cos.
                let first = (f * t + p[0]).sin_cos();
                let sc: [(f64, f64); 3] = core::array::from_fn(|i| {
                    if p[i] == p[0] {
                        first
                    } else {
                        (f * t + p[i]).sin_cos()
                    }
                });
                (
                    Vector3::from_fn(|i, _| a[i] * sc[i].1),
                    Vector3::from_fn(|i, _| -a[i] * f * sc[i].0),
                )
            }
            AttitudeRef::Hold { .. } => (Vector3::zeros(), Vector3::zeros()),
        }
    }
}

/// The altitude references quadctl ships.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AltitudeRef {
    /// (90) with R9 and R10: `z_d = (A1/2)(1 − cos(πt/T_r))` for `t < T_r`, then
    /// `z_d = (A2/2)(cos((2π/ω_r)(t − T_r)) − 1) + A1`, with `ω_r` read as a period (s).
    /// Paper: A1 = 2 m, A2 = 0.5 m, T_r = 8 s, ω_r = 3π.
    Xian2015 {
        /// `A1` (m): the height reached at `T_r`. Paper: 2.
        a1_m: f64,
        /// `A2` (m): peak-to-peak amplitude of the oscillation after `T_r`, below `A1`. Paper: 0.5.
        a2_m: f64,
        /// `T_r` (s). Paper: 8.
        rise_time_s: f64,
        /// `ω_r` read as a period (s, R10): the oscillation's angular frequency is `2π/ω_r`. Paper: 3π.
        omega_r_s: f64,
    },
    /// A constant altitude.
    Constant {
        /// `z_d` (m, up).
        z_m: f64,
    },
}

impl AltitudeReference for AltitudeRef {
    #[inline]
    fn at(&self, t: f64) -> AltitudeSample {
        match *self {
            AltitudeRef::Xian2015 {
                a1_m,
                a2_m,
                rise_time_s: tr,
                omega_r_s,
            } => {
                if t < tr {
                    let w = core::f64::consts::PI / tr;
                    let (s, c) = (w * t).sin_cos();
                    AltitudeSample {
                        z_m: 0.5 * a1_m * (1.0 - c),
                        zdot_m_s: 0.5 * a1_m * w * s,
                        zddot_m_s2: 0.5 * a1_m * w * w * c,
                        zdddot_m_s3: -0.5 * a1_m * w * w * w * s,
                    }
                } else {
                    let w = 2.0 * core::f64::consts::PI / omega_r_s;
                    let (s, c) = (w * (t - tr)).sin_cos();
                    AltitudeSample {
                        z_m: 0.5 * a2_m * (c - 1.0) + a1_m,
                        zdot_m_s: -0.5 * a2_m * w * s,
                        zddot_m_s2: -0.5 * a2_m * w * w * c,
                        zdddot_m_s3: 0.5 * a2_m * w * w * w * s,
                    }
                }
            }
            AltitudeRef::Constant { z_m } => AltitudeSample {
                z_m,
                zdot_m_s: 0.0,
                zddot_m_s2: 0.0,
                zdddot_m_s3: 0.0,
            },
        }
    }
}

/// The reference at an instant: `q_d` (propagated by (7)), `ω_d`, `ω̇_d` and the altitude sample.
#[inline]
pub fn full_reference(
    q_d: &Quat<f64>,
    omega_d: &Vector3<f64>,
    omega_d_dot: &Vector3<f64>,
    alt: &AltitudeSample,
) -> quadctl_core::baseline::FullReference<f64> {
    quadctl_core::baseline::FullReference {
        q_d: *q_d,
        omega_d_rad_s: *omega_d,
        omega_d_dot_rad_s2: *omega_d_dot,
        z_d_m: alt.z_m,
        zdot_d_m_s: alt.zdot_m_s,
        zddot_d_m_s2: alt.zddot_m_s2,
    }
}

/// The closed form of R3 for (89), (91): `q_d = [cos(φ/2), sin(φ/2)/√3 (1,1,1)]`,
/// `φ = 0.3√3 sin t`. A test oracle for the propagated `q_d`.
pub fn xian2015_qd_closed_form(t: f64) -> Quat<f64> {
    let phi = 0.3 * 3f64.sqrt() * t.sin();
    let s = (0.5 * phi).sin() / 3f64.sqrt();
    Quat::new((0.5 * phi).cos(), s, s, s)
}
