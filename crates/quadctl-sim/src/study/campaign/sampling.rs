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

/// The number recorded for a drawn value `v` of `dist`: the value, or for a choice holding any
/// value that is not a number (a string, a boolean, a table) the index of the drawn one in
/// `values`, for every draw of it (a column of one kind: an index is never read as a value).
fn recorded(dist: &Dist, v: &toml::Value) -> f64 {
    match dist {
        Dist::Choice { values } if values.iter().any(|x| as_f64(x).is_none()) => {
            values.iter().position(|x| x == v).map(|i| i as f64)
        }
        _ => as_f64(v),
    }
    .unwrap_or(f64::NAN)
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

/// The rotation angle of a rotation uniform on SO(3) given that its angle is at most `max_rad`
/// (in (0, π]), at probability `u` ∈ [0, 1): the inverse of its distribution function. The
/// angle of a uniform rotation has the density (1 − cos θ)/π on [0, π], so its distribution
/// function is h(θ)/π with h(θ) = θ − sin θ, and given θ ≤ θ_m it is
/// G(s θ_m) = s³ k(s θ_m)/k(θ_m) for s ∈ [0, 1], with k(θ) = h(θ)/θ³, which has no cancellation
/// or underflow at small angles (a series there). G increases in s; 64 bisections solve
/// G = u to the last bit in a fixed time, for any θ_m (a rejection draw needs about
/// π/h(θ_m) tries: 10⁶ at 1.3°, forever at 10⁻³⁰⁰ °).
pub(super) fn within_angle(u: f64, max_rad: f64) -> f64 {
    /// k(θ) = (θ − sin θ)/θ³ = Σₙ (−θ²)ⁿ/(2n+3)!: the series below 0.5 rad (its eighth term
    /// is below 10⁻¹⁷ of the first), the closed form above.
    fn k(th: f64) -> f64 {
        if th < 0.5 {
            let t2 = th * th;
            let mut term = 1.0 / 6.0;
            let mut sum = term;
            for n in 1..8 {
                term *= -t2 / f64::from((2 * n + 2) * (2 * n + 3));
                sum += term;
            }
            sum
        } else {
            (th - th.sin()) / (th * th * th)
        }
    }
    let km = k(max_rad);
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if mid * mid * mid * k(mid * max_rad) / km < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi) * max_rad).min(max_rad)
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
        if spec.per_element && !cur.is_array() {
            return Err(ConfigError::invalid(
                &spec.key,
                crate::text::quoted(&cur.to_string()),
                "per_element = true draws each element of an array: this key holds one value",
            ));
        }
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
        // A relative draw multiplies the base: of 0 it is 0 in every run, a parameter in name only.
        let zero = match &base {
            Base::Relative(b) => (*b == 0.0).then(|| vec![*b]),
            Base::RelativeArray(b, _) => b.iter().all(|v| *v == 0.0).then(|| b.clone()),
            _ => None,
        };
        if let Some(z) = zero {
            let shown: &dyn std::fmt::Debug = if z.len() == 1 { &z[0] } else { &z };
            return Err(ConfigError::invalid(
                &spec.key,
                shown,
                "a relative draw multiplies the base value, which is 0 here: every run would draw 0; draw it absolutely (relative = false)",
            ));
        }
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
                    rec.push((c.clone(), recorded(&p.dist, v)));
                }
                toml::Value::Array(vals)
            }
            Base::One => {
                let v = draw(rng, &p.dist);
                rec.push((p.key.clone(), recorded(&p.dist, &v)));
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
        AttitudeSampling::WithinAngle { max_angle_deg } => {
            let th = within_angle(rng.random(), max_angle_deg.to_radians());
            // A uniform axis: z uniform in [−1, 1], the azimuth uniform (Archimedes).
            let z: f64 = rng.random_range(-1.0..=1.0);
            let phi = rng.random_range(0.0..core::f64::consts::TAU);
            let r = (1.0 - z * z).max(0.0).sqrt();
            let axis = Vector3::new(r * phi.cos(), r * phi.sin(), z);
            let q = Quat::from_axis_angle(&axis, th);
            if rng.random::<bool>() {
                q.scale(-1.0)
            } else {
                q
            } // both hemispheres
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The distribution function of the angle of a uniform rotation given θ ≤ θ_m, written
    /// directly: (θ − sin θ)/(θ_m − sin θ_m).
    fn cdf(th: f64, max: f64) -> f64 {
        (th - th.sin()) / (max - max.sin())
    }

    fn draws(max_deg: f64, n: usize) -> Vec<Quat<f64>> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let a = AttitudeSampling::WithinAngle {
            max_angle_deg: max_deg,
        };
        (0..n).map(|_| initial_attitude(&mut rng, &a)).collect()
    }

    #[test]
    fn within_angle_follows_the_uniform_rotations_angle_law() {
        let n = 20_000;
        for max_deg in [180.0, 120.0, 10.0, 0.15] {
            let max = f64::to_radians(max_deg);
            let mut th: Vec<f64> = draws(max_deg, n).iter().map(|q| q.angle_rad()).collect();
            th.sort_by(f64::total_cmp);
            assert!(th[n - 1] <= max * (1.0 + 1e-12), "{max_deg}: {}", th[n - 1]);
            // Kolmogorov–Smirnov against the closed form: 1.63/√n is the 1 % critical value
            // (the draws are seeded: the test is deterministic).
            let ks = th
                .iter()
                .enumerate()
                .map(|(i, &t)| {
                    let f = cdf(t, max);
                    (f - i as f64 / n as f64)
                        .abs()
                        .max((f - (i + 1) as f64 / n as f64).abs())
                })
                .fold(0.0, f64::max);
            assert!(ks < 1.63 / (n as f64).sqrt(), "{max_deg}°: KS {ks}");
        }
        // At 180° the rotation is uniform on SO(3): each quaternion component's square has mean
        // 1/4 (uniform on S³).
        let q = draws(180.0, n);
        for c in 0..4 {
            let m: f64 = q
                .iter()
                .map(|q| [q.w, q.v.x, q.v.y, q.v.z][c].powi(2))
                .sum::<f64>()
                / n as f64;
            assert!((m - 0.25).abs() < 0.01, "component {c}: {m}");
        }
    }

    #[test]
    fn within_angle_inverts_its_distribution_function_at_any_scale() {
        for max in [std::f64::consts::PI, 2.0, 0.5, 0.499, 1e-3] {
            for i in 0..=100 {
                let u = f64::from(i) / 100.0;
                let th = within_angle(u, max);
                assert!((0.0..=max).contains(&th));
                assert!(
                    (cdf(th, max) - u).abs() < 1e-9,
                    "{max} {u}: {}",
                    cdf(th, max)
                );
            }
        }
        // Angles far below where θ − sin θ underflows: s³ in the limit, never above θ_m.
        for max in [1e-300_f64.to_radians(), 1e-200, 1e-20] {
            for u in [0.0, 0.125, 0.5, 0.999] {
                let th = within_angle(u, max);
                assert!(th <= max && th >= 0.0);
                assert!(
                    (th / max - u.cbrt()).abs() < 1e-12,
                    "{max} {u}: {}",
                    th / max
                );
            }
        }
        // A draw at 1e-300 ° takes no longer than any other (it used to reject for minutes).
        let t = std::time::Instant::now();
        let q = draws(1e-300, 1000);
        assert!(t.elapsed() < std::time::Duration::from_secs(1));
        assert!(q.iter().all(|q| q.w.abs() == 1.0 && q.norm().is_finite()));
    }
}
