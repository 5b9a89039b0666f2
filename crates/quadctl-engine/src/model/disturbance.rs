//! Disturbance signals (92), one per channel.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::plant::DisturbanceValue;

/// A scalar signal of time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Signal {
    /// Identically zero.
    #[serde(deserialize_with = "no_fields")]
    Zero,
    /// `offset + amplitude · sin(freq · t + phase)`.
    Sinusoid {
        /// Amplitude (in the channel's unit: N·m or N).
        amplitude: f64,
        /// Angular frequency (rad/s).
        freq_rad_s: f64,
        #[serde(default)]
        /// Phase (rad); default 0.
        phase_rad: f64,
        #[serde(default)]
        /// Constant offset (channel's unit); default 0.
        offset: f64,
    },
}

impl Signal {
    #[inline]
    /// The signal at time `t` (s).
    pub fn value(&self, t: f64) -> f64 {
        match *self {
            Signal::Zero => 0.0,
            Signal::Sinusoid {
                amplitude,
                freq_rad_s,
                phase_rad,
                offset,
            } => offset + amplitude * (freq_rad_s * t + phase_rad).sin(),
        }
    }

    /// Time derivative.
    #[inline]
    pub fn rate(&self, t: f64) -> f64 {
        match *self {
            Signal::Zero => 0.0,
            Signal::Sinusoid {
                amplitude,
                freq_rad_s,
                phase_rad,
                ..
            } => amplitude * freq_rad_s * (freq_rad_s * t + phase_rad).cos(),
        }
    }

    /// `sup_t |value|`.
    pub fn bound(&self) -> f64 {
        match *self {
            Signal::Zero => 0.0,
            Signal::Sinusoid {
                amplitude, offset, ..
            } => offset.abs() + amplitude.abs(),
        }
    }

    /// `sup_t |rate|`.
    pub fn rate_bound(&self) -> f64 {
        match *self {
            Signal::Zero => 0.0,
            Signal::Sinusoid {
                amplitude,
                freq_rad_s,
                ..
            } => (amplitude * freq_rad_s).abs(),
        }
    }

    /// Scales the signal by `k` (amplitude and offset).
    pub fn scaled(&self, k: f64) -> Self {
        match *self {
            Signal::Zero => Signal::Zero,
            Signal::Sinusoid {
                amplitude,
                freq_rad_s,
                phase_rad,
                offset,
            } => Signal::Sinusoid {
                amplitude: amplitude * k,
                freq_rad_s,
                phase_rad,
                offset: offset * k,
            },
        }
    }
}

/// The disturbances of (1): `τ_d` per body axis and `d_z`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Disturbances {
    /// `τ_d1, τ_d2, τ_d3` (N·m). Paper (92): 0.2 sin t each.
    pub torque_nm: [Signal; 3],
    /// `d_z` (N). Paper (92): 4 sin t.
    pub force_z_n: Signal,
}

impl Disturbances {
    /// The channels in the order torque 1–3, force.
    #[inline]
    pub fn channels(&self) -> [&Signal; 4] {
        [
            &self.torque_nm[0],
            &self.torque_nm[1],
            &self.torque_nm[2],
            &self.force_z_n,
        ]
    }

    /// The disturbance at `t`. Channels that share a frequency and phase (all four in (92))
    /// share one `sin`.
    #[inline]
    pub fn at(&self, t: f64) -> DisturbanceValue {
        let chans = self.channels();
        let mut memo: Option<(f64, f64, f64)> = None; // (freq, phase, sin)
        let mut v = [0.0; 4];
        for (out, s) in v.iter_mut().zip(chans) {
            *out = match *s {
                Signal::Zero => 0.0,
                Signal::Sinusoid {
                    amplitude,
                    freq_rad_s,
                    phase_rad,
                    offset,
                } => {
                    let sn = match memo {
                        Some((f, p, sn)) if f == freq_rad_s && p == phase_rad => sn,
                        _ => {
                            let sn = (freq_rad_s * t + phase_rad).sin();
                            memo = Some((freq_rad_s, phase_rad, sn));
                            sn
                        }
                    };
                    offset + amplitude * sn
                }
            };
        }
        DisturbanceValue {
            torque_nm: Vector3::new(v[0], v[1], v[2]),
            force_z_n: v[3],
        }
    }
}

/// The body of a `kind` that has no fields: `{ kind = "…" }` and nothing else. Put on the unit
/// variants of internally tagged enums (`#[serde(deserialize_with = "…")]`), because serde's
/// `deny_unknown_fields` does not reach them: without it `{ kind = "sign", phi = 0.01 }` would
/// load as `sign` and drop `phi` without a word.
pub fn no_fields<'de, D: serde::Deserializer<'de>>(d: D) -> Result<(), D::Error> {
    struct V;
    impl<'de> serde::de::Visitor<'de> for V {
        type Value = ();
        fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("no fields besides `kind`")
        }
        fn visit_unit<E: serde::de::Error>(self) -> Result<(), E> {
            Ok(())
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, mut m: A) -> Result<(), A::Error> {
            match m.next_key::<String>()? {
                None => Ok(()),
                Some(k) => Err(serde::de::Error::unknown_field(&k, &[])),
            }
        }
    }
    d.deserialize_any(V)
}
