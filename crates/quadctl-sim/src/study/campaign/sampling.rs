//! A campaign's draws: run `i`'s values from its own ChaCha8 stream (campaign seed, stream `i`),
//! the initial attitude, and the scenario they make of the base.

use super::*;

pub(super) fn draw(rng: &mut ChaCha8Rng, d: &Dist) -> toml::Value {
    match d {
        Dist::Uniform { low, high } => toml::Value::Float(rng.random_range(*low..*high)),
        Dist::Normal { mean, std } => {
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random::<f64>();
            toml::Value::Float(
                mean + std * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos(),
            )
        }
        Dist::LogUniform { low, high } => {
            toml::Value::Float(rng.random_range(low.ln()..high.ln()).exp())
        }
        Dist::Choice { values } => values[rng.random_range(0..values.len())].clone(),
    }
}

pub(super) fn as_f64(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

pub(super) fn unit_quat(rng: &mut ChaCha8Rng) -> Quat<f64> {
    loop {
        let q = Quat::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        );
        let n = q.norm();
        if n > 1e-3 && n <= 1.0 {
            return q.scale(1.0 / n);
        }
    }
}

/// What run `index` draws.
#[derive(Clone, Debug, PartialEq)]
pub struct Draw {
    /// The overrides applied to the base scenario.
    pub set: Vec<Override>,
    /// `(column, value)` of each sampled parameter.
    pub params: Vec<(String, f64)>,
    /// Angle of the initial attitude error relative to `q_d(0)` (deg), when sampled.
    pub attitude_angle_deg: Option<f64>,
    /// Seed of the run's own random choices (sensor noise).
    pub run_seed: u64,
}

/// The base value a parameter draws against, read once.
pub(super) enum Base {
    /// A relative draw on an array: the base elements and their column names.
    RelativeArray(Vec<f64>, Vec<String>),
    /// A relative draw on a number.
    Relative(f64),
    /// One draw per element of an array: the column names.
    PerElement(Vec<String>),
    /// One draw.
    One,
}

/// One `[[param]]`, its key parsed and its base value read once.
pub(super) struct Plan<'a> {
    pub(super) spec: &'a ParamSpec,
    pub(super) key: KeyPath,
    pub(super) base: Base,
}

impl<'a> Plan<'a> {
    pub(super) fn new(spec: &'a ParamSpec, table: &toml::Table) -> Result<Self, ConfigError> {
        let key = KeyPath::parse(&spec.key).map_err(|r| ConfigError::invalid(&spec.key, "", r))?;
        let cur = key
            .get(table)
            .map_err(|_| ConfigError::invalid(&spec.key, "", "no such key in the base scenario"))?;
        let columns = |n: usize| (0..n).map(|i| key.element(i)).collect::<Vec<_>>();
        let base = match (cur, spec.relative) {
            (toml::Value::Array(a), true) => Base::RelativeArray(
                a.iter().map(|e| as_f64(e).unwrap_or(f64::NAN)).collect(),
                columns(a.len()),
            ),
            (_, true) => Base::Relative(as_f64(cur).ok_or_else(|| {
                ConfigError::invalid(
                    &spec.key,
                    cur.to_string(),
                    "a relative draw needs a numeric base value",
                )
            })?),
            (toml::Value::Array(a), false) if spec.per_element => {
                Base::PerElement(columns(a.len()))
            }
            _ => Base::One,
        };
        Ok(Self { spec, key, base })
    }

    /// Draws the parameter: its override, its recorded columns pushed on `rec`.
    pub(super) fn draw(&self, rng: &mut ChaCha8Rng, rec: &mut Vec<(String, f64)>) -> Override {
        let (p, key) = (self.spec, &self.key);
        let num = |rng: &mut ChaCha8Rng| as_f64(&draw(rng, &p.dist)).unwrap_or(f64::NAN);
        let value = match &self.base {
            Base::RelativeArray(base, cols) => {
                let one = num(rng);
                let vals: Vec<f64> = base
                    .iter()
                    .map(|b| b * if p.per_element { num(rng) } else { one })
                    .collect();
                rec.extend(cols.iter().cloned().zip(vals.iter().copied()));
                toml::Value::Array(vals.into_iter().map(toml::Value::Float).collect())
            }
            Base::Relative(b) => {
                let v = b * num(rng);
                rec.push((p.key.clone(), v));
                toml::Value::Float(v)
            }
            Base::PerElement(cols) => {
                let vals: Vec<toml::Value> = cols.iter().map(|_| draw(rng, &p.dist)).collect();
                for (c, v) in cols.iter().zip(&vals) {
                    rec.push((c.clone(), as_f64(v).unwrap_or(f64::NAN)));
                }
                toml::Value::Array(vals)
            }
            Base::One => {
                let v = draw(rng, &p.dist);
                rec.push((p.key.clone(), as_f64(&v).unwrap_or(f64::NAN)));
                v
            }
        };
        Override::new(key.clone(), value)
    }
}

/// A campaign's sampling, prepared once against its base: keys parsed, base values read.
pub struct Sampler<'a> {
    pub(super) campaign: &'a CampaignConfig,
    pub(super) plans: Vec<Plan<'a>>,
    pub(super) q_d0: Quat<f64>,
    pub(super) seed_key: KeyPath,
    pub(super) q_key: KeyPath,
}

impl<'a> Sampler<'a> {
    /// Prepares the sampling of `c` against the parsed base scenario `base` with initial reference `q_d0`.
    pub fn new(
        c: &'a CampaignConfig,
        base: &toml::Table,
        q_d0: &Quat<f64>,
    ) -> Result<Self, ConfigError> {
        let plans = c
            .params
            .iter()
            .map(|p| Plan::new(p, base))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            campaign: c,
            plans,
            q_d0: *q_d0,
            seed_key: KeyPath::parse("seed").expect("a valid key"),
            q_key: KeyPath::parse("initial.q").expect("a valid key"),
        })
    }

    /// The overrides and recorded parameters of run `index`.
    pub fn draw(&self, index: u64) -> Draw {
        let c = self.campaign;
        let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
        rng.set_stream(index);
        let run_seed: u64 = rng.random();
        // TOML integers are i64.
        let mut set = vec![Override::new(self.seed_key.clone(), (run_seed >> 1) as i64)];
        let mut rec = Vec::new();
        for p in &self.plans {
            set.push(p.draw(&mut rng, &mut rec));
        }
        let angle = c.attitude.as_ref().map(|a| {
            let dq = initial_attitude(&mut rng, a);
            let q0 = self.q_d0 * dq;
            let q = [q0.w, q0.v.x, q0.v.y, q0.v.z].map(toml::Value::Float);
            set.push(Override::new(self.q_key.clone(), q.to_vec()));
            dq.angle_rad().to_degrees()
        });
        if let Some(a) = angle {
            rec.push(("attitude_angle_deg".into(), a));
        }
        Draw {
            set,
            params: rec,
            attitude_angle_deg: angle,
            run_seed,
        }
    }
}

/// The overrides and recorded parameters of run `index` (see [`Sampler`], which prepares the
/// sampling once for many runs).
pub fn sample(
    c: &CampaignConfig,
    base: &toml::Table,
    q_d0: &Quat<f64>,
    index: u64,
) -> Result<Draw, ConfigError> {
    Ok(Sampler::new(c, base, q_d0)?.draw(index))
}

/// The initial attitude error `dq` relative to `q_d(0)`.
pub(super) fn initial_attitude(rng: &mut ChaCha8Rng, a: &AttitudeSampling) -> Quat<f64> {
    match a {
        AttitudeSampling::UniformSo3 => unit_quat(rng),
        AttitudeSampling::WithinAngle { max_angle_deg } => loop {
            let q = unit_quat(rng);
            if q.angle_rad().to_degrees() <= *max_angle_deg {
                break q;
            }
        },
        AttitudeSampling::AngleSweep { max_angle_deg } => {
            let th = rng.random_range(0.0..=max_angle_deg.to_radians());
            let axis = loop {
                let v = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let n = v.norm();
                if n > 1e-3 && n <= 1.0 {
                    break v / n;
                }
            };
            let q = Quat::from_axis_angle(&axis, th);
            if rng.random::<bool>() {
                q.scale(-1.0)
            } else {
                q
            } // both hemispheres
        }
    }
}
