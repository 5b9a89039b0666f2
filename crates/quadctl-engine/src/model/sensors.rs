//! Sensor models: what an output-feedback controller is given instead of the true `q` and `z`.
//!
//! Attitude: `q_m = q ⊗ δq_bias ⊗ δq_noise`, with `δq` the rotation by a rotation vector (bias:
//! fixed per axis; noise: N(0, σ²) per axis, i.e. a random small rotation), then an optional
//! per-component quantum (renormalised). Altitude: `z_m = z + bias + N(0, σ²)`, optionally
//! quantised. Noise is drawn from a ChaCha8 stream seeded per run, so a seed reproduces a run bit
//! for bit. In sampled-data mode: latency (whole controller ticks); a sensor rate below the
//! controller rate (the last sample is held); and a sensor rate `n` times the controller rate
//! (oversampling: the controller gets the **mean** of the `n` samples taken since its last tick,
//! the last one at the tick, as an IMU or barometer pipeline that oversamples and decimates
//! does: independent noise averages down to σ/√n, at the price of an averaging delay of
//! `(n − 1)/2` sensor periods; the latest sample alone would make the faster sensor pointless).
//! A measurement never carries ω or ż.

use std::collections::VecDeque;

use nalgebra::Vector3;
use quadctl_core::Quat;
use quadctl_core::ofb::OutputMeasurement;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Sensor configuration (`[sensors]`). The default is the paper's: exact, instantaneous.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Rate of new samples (Hz); 0 = a new sample at every controller tick. Sampled mode only.
    /// Below the controller rate the last sample is held; above it, it must be a whole multiple
    /// `n` of the controller rate (with a period of whole plant steps) and each tick gets the
    /// mean of the `n` samples since the last tick.
    #[serde(default)]
    pub rate_hz: f64,
    /// Standard deviation of the attitude noise rotation, per axis (deg).
    #[serde(default)]
    pub attitude_noise_deg: f64,
    /// Constant attitude bias, as a rotation vector in the body frame (deg).
    #[serde(default)]
    pub attitude_bias_deg: [f64; 3],
    /// Quantum of each quaternion component (e.g. 1/32768 for int16); 0 = none.
    #[serde(default)]
    pub attitude_quantum: f64,
    /// Standard deviation of the altitude noise (m).
    #[serde(default)]
    pub altitude_noise_m: f64,
    /// Constant altitude bias (m).
    #[serde(default)]
    pub altitude_bias_m: f64,
    /// Altitude quantum (m); 0 = none.
    #[serde(default)]
    pub altitude_quantum_m: f64,
    /// Latency in whole controller ticks. Sampled mode only.
    #[serde(default)]
    pub latency_ticks: u32,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            rate_hz: 0.0,
            attitude_noise_deg: 0.0,
            attitude_bias_deg: [0.0; 3],
            attitude_quantum: 0.0,
            altitude_noise_m: 0.0,
            altitude_bias_m: 0.0,
            altitude_quantum_m: 0.0,
            latency_ticks: 0,
        }
    }
}

impl SensorConfig {
    /// Exact and instantaneous (the paper).
    pub fn is_ideal(&self) -> bool {
        *self == Self::default()
    }

    /// Whether any random draw is needed.
    pub fn is_noisy(&self) -> bool {
        self.attitude_noise_deg > 0.0 || self.altitude_noise_m > 0.0
    }
}

/// One draw of the noise: a rotation vector (rad) and an altitude offset (m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoiseDraw {
    /// Attitude noise: a rotation vector (rad) applied in the body frame (`q ⊗ bias ⊗ exp(r)`).
    pub rotation_rad: Vector3<f64>,
    /// Altitude noise (m), added to `z`.
    pub altitude_m: f64,
}

fn rotation(r: &Vector3<f64>) -> Quat<f64> {
    let a = r.norm();
    if a > 0.0 {
        Quat::from_axis_angle(&(r / a), a)
    } else {
        Quat::identity()
    }
}

fn quantise(v: f64, q: f64) -> f64 {
    if q > 0.0 { (v / q).round() * q } else { v }
}

/// A sensor with its random stream and, in sampled mode, its sample-and-delay line.
pub struct Sensors {
    cfg: SensorConfig,
    /// Exact measurement: `corrupt` is the identity (decided once, not per stage).
    ideal: bool,
    /// Noise to draw (decided once, not per step).
    noisy: bool,
    bias: Quat<f64>,
    rng: ChaCha8Rng,
    line: VecDeque<OutputMeasurement<f64>>,
    /// Index of the next sample instant `j / rate_hz` (sample and hold).
    next_sample: u64,
    latest: Option<OutputMeasurement<f64>>,
    /// Samples per controller tick (oversampling); 1 = one sample per tick.
    per_tick: u32,
    /// Sum of the oversampled measurements since the last tick: quaternion components (each
    /// sample flipped into the hemisphere of the running sum), altitude, count.
    acc_q: [f64; 4],
    acc_z: f64,
    acc_n: u32,
}

impl Sensors {
    /// The sensor of `cfg`, its noise drawn from ChaCha8 seeded with `seed`.
    pub fn new(cfg: &SensorConfig, seed: u64) -> Self {
        let bias = rotation(&Vector3::from(cfg.attitude_bias_deg).map(f64::to_radians));
        Self {
            cfg: *cfg,
            ideal: cfg.is_ideal(),
            noisy: cfg.is_noisy(),
            bias,
            rng: ChaCha8Rng::seed_from_u64(seed),
            line: VecDeque::new(),
            next_sample: 0,
            latest: None,
            per_tick: 1,
            acc_q: [0.0; 4],
            acc_z: 0.0,
            acc_n: 0,
        }
    }

    /// Oversampling: `n` samples per controller tick, averaged at the tick (`n = 1`: none).
    pub fn with_oversampling(mut self, n: u32) -> Self {
        self.per_tick = n.max(1);
        self
    }

    /// Samples per controller tick.
    pub fn oversampling(&self) -> u32 {
        self.per_tick
    }

    /// Sampled mode with oversampling: one sample between ticks (at a sensor instant), added to
    /// the mean the next tick reads.
    pub fn oversample(&mut self, q: &Quat<f64>, z_m: f64) {
        let d = self.draw();
        let m = self.corrupt(q, z_m, &d);
        let mut a = m.q.to_array();
        if self.acc_n > 0 {
            // q and −q are one attitude: add each sample in the hemisphere of the sum.
            let dot: f64 = a.iter().zip(&self.acc_q).map(|(x, y)| x * y).sum();
            if dot < 0.0 {
                a = a.map(|v| -v);
            }
        }
        for (s, v) in self.acc_q.iter_mut().zip(a) {
            *s += v;
        }
        self.acc_z += m.z_m;
        self.acc_n += 1;
    }

    /// The mean of the oversampled measurements since the last tick (renormalised quaternion),
    /// and a fresh accumulator.
    fn take_mean(&mut self) -> OutputMeasurement<f64> {
        let n = f64::from(self.acc_n);
        let q = Quat::from_array(self.acc_q);
        let m = OutputMeasurement {
            q: q.normalized().unwrap_or(q),
            z_m: self.acc_z / n,
        };
        self.acc_q = [0.0; 4];
        self.acc_z = 0.0;
        self.acc_n = 0;
        m
    }

    /// A standard normal by Box–Muller (two uniforms from the run's stream).
    fn normal(&mut self) -> f64 {
        let u1: f64 = 1.0 - self.rng.random::<f64>(); // (0, 1]
        let u2: f64 = self.rng.random::<f64>();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// Draws the noise of one sample (zero, without touching the stream, when noise-free).
    #[inline(always)]
    pub fn draw(&mut self) -> NoiseDraw {
        if self.noisy {
            self.draw_noise()
        } else {
            NoiseDraw::default()
        }
    }

    #[inline(never)]
    fn draw_noise(&mut self) -> NoiseDraw {
        let s = self.cfg.attitude_noise_deg.to_radians();
        let rotation_rad = Vector3::new(self.normal(), self.normal(), self.normal()) * s;
        let altitude_m = self.normal() * self.cfg.altitude_noise_m;
        NoiseDraw {
            rotation_rad,
            altitude_m,
        }
    }

    /// The measurement of true `q`, `z` with a given draw (the exact one inlined: the
    /// continuous loop measures at every stage).
    #[inline(always)]
    pub fn corrupt(&self, q: &Quat<f64>, z_m: f64, d: &NoiseDraw) -> OutputMeasurement<f64> {
        if self.ideal {
            OutputMeasurement { q: *q, z_m }
        } else {
            self.corrupt_inexact(q, z_m, d)
        }
    }

    #[inline(never)]
    fn corrupt_inexact(&self, q: &Quat<f64>, z_m: f64, d: &NoiseDraw) -> OutputMeasurement<f64> {
        let c = &self.cfg;
        let mut qm = *q * self.bias * rotation(&d.rotation_rad);
        if c.attitude_quantum > 0.0 {
            let a = qm.to_array().map(|v| quantise(v, c.attitude_quantum));
            qm = Quat::from_array(a).normalized().unwrap_or(qm);
        }
        OutputMeasurement {
            q: qm,
            z_m: quantise(z_m + c.altitude_bias_m + d.altitude_m, c.altitude_quantum_m),
        }
    }

    /// Sampled mode: the measurement the controller reads at the tick at `t_s`, with the sensor
    /// rate (sample and hold) and the latency (whole ticks) applied.
    /// With oversampling, the tick's own sample completes the mean of the samples since the last
    /// tick; at the first tick the sensor has been running on the vehicle held at its initial
    /// state, so all `n` samples are of that state (the noise level is the same from t = 0).
    pub fn at_tick(&mut self, t_s: f64, q: &Quat<f64>, z_m: f64) -> OutputMeasurement<f64> {
        if self.per_tick > 1 {
            if self.latest.is_none() {
                for _ in 1..self.per_tick {
                    self.oversample(q, z_m);
                }
            }
            self.oversample(q, z_m);
            let m = self.take_mean();
            self.latest = Some(m);
            return self.delayed(m);
        }
        // Sample instants j / rate_hz, counted (a running sum of periods drifts by ulps and would
        // now and then hold a sample one tick too long), with a tolerance of 1e-9 period.
        let rate = self.cfg.rate_hz;
        let due =
            self.latest.is_none() || rate <= 0.0 || t_s * rate + 1e-9 >= self.next_sample as f64;
        if due {
            let d = self.draw();
            self.latest = Some(self.corrupt(q, z_m, &d));
            if rate > 0.0 {
                while self.next_sample as f64 <= t_s * rate + 1e-9 {
                    self.next_sample += 1;
                }
            }
        }
        let m = self.latest.expect("set above");
        self.delayed(m)
    }

    /// The latency line: pushes this tick's measurement, returns the one `latency_ticks` old.
    fn delayed(&mut self, m: OutputMeasurement<f64>) -> OutputMeasurement<f64> {
        self.line.push_back(m);
        while self.line.len() > self.cfg.latency_ticks as usize + 1 {
            self.line.pop_front();
        }
        // Until the line fills, the controller sees the first sample (the vehicle at rest before t = 0).
        *self.line.front().expect("non-empty")
    }
}
