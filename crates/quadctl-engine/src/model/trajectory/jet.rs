//! Jets: a value and its first four time derivatives, combined by Leibniz's rule and Faà di
//! Bruno's formula, and the polynomial profiles (rest to rest, the ramped phase) written with them.

/// A value and its first four time derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet(pub [f64; 5]);

impl Jet {
    /// A constant.
    pub fn constant(v: f64) -> Self {
        Jet([v, 0.0, 0.0, 0.0, 0.0])
    }
    /// `k · self`.
    pub fn scale(self, k: f64) -> Self {
        Jet(self.0.map(|d| d * k))
    }
}

impl core::ops::Add for Jet {
    type Output = Jet;
    /// `self + o`.
    fn add(self, o: Self) -> Self {
        Jet(core::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl core::ops::Mul for Jet {
    type Output = Jet;
    /// `self · o` (Leibniz).
    fn mul(self, o: Self) -> Self {
        const BINOM: [[f64; 5]; 5] = [
            [1.0, 0.0, 0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 1.0, 0.0, 0.0],
            [1.0, 3.0, 3.0, 1.0, 0.0],
            [1.0, 4.0, 6.0, 4.0, 1.0],
        ];
        Jet(core::array::from_fn(|n| {
            (0..=n).map(|k| BINOM[n][k] * self.0[k] * o.0[n - k]).sum()
        }))
    }
}

impl Jet {
    /// `(sin u, cos u)` (Faà di Bruno to the fourth derivative).
    pub fn sin_cos(self) -> (Self, Self) {
        let [u0, u1, u2, u3, u4] = self.0;
        let (s, c) = u0.sin_cos();
        // For h = f(u) with f' = g, f'' = −f: h⁽ⁿ⁾ in f(u0) = a, g(u0) = b.
        let comp = |a: f64, b: f64| {
            Jet([
                a,
                b * u1,
                -a * u1 * u1 + b * u2,
                -b * u1 * u1 * u1 - 3.0 * a * u1 * u2 + b * u3,
                a * u1.powi(4) - 6.0 * b * u1 * u1 * u2 - 3.0 * a * u2 * u2 - 4.0 * a * u1 * u3
                    + b * u4,
            ])
        };
        (comp(s, c), comp(c, -s))
    }
}

/// The jet in t of `Σ a_k x^k` at `x = (t − t0)/T` (`inv_t = 1/T`).
pub fn poly_jet(a: &[f64], x: f64, inv_t: f64) -> Jet {
    let mut out = [0.0; 5];
    let mut scale = 1.0;
    for (n, o) in out.iter_mut().enumerate() {
        // n-th derivative in x: Σ_k a_k k!/(k−n)! x^(k−n), by Horner.
        let mut v = 0.0;
        for k in (n..a.len()).rev() {
            let falling: f64 = ((k - n + 1)..=k).map(|j| j as f64).product();
            v = v * x + a[k] * falling;
        }
        *o = v * scale;
        scale *= inv_t;
    }
    Jet(out)
}

/// `126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹`: 0 → 1 with derivatives 1–4 zero at both ends.
pub(super) const REST_TO_REST: [f64; 10] =
    [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
/// `∫σ` of the 7th-degree smoothstep `σ = 35x⁴ − 84x⁵ + 70x⁶ − 20x⁷`: `7x⁵ − 14x⁶ + 10x⁷ − 2.5x⁸`.
pub(super) const SMOOTHSTEP_INTEGRAL: [f64; 9] = [0.0, 0.0, 0.0, 0.0, 0.0, 7.0, -14.0, 10.0, -2.5];

/// `0 → 1` over `[t0, t0 + T]` along [`REST_TO_REST`] (constant outside).
pub(super) fn rest_to_rest(t: f64, t0: f64, dur: f64) -> Jet {
    if t <= t0 {
        Jet::constant(0.0)
    } else if t >= t0 + dur {
        Jet::constant(1.0)
    } else {
        poly_jet(&REST_TO_REST, (t - t0) / dur, 1.0 / dur)
    }
}

/// The phase `φ(t)` whose rate ramps from 0 to `w` over `ramp` (smoothstep), then stays.
pub(super) fn ramped_phase(t: f64, w: f64, ramp: f64) -> Jet {
    if ramp == 0.0 {
        // No ramp: at full rate from t = 0 (and before).
        Jet([w * t, w, 0.0, 0.0, 0.0])
    } else if t <= 0.0 {
        Jet::constant(0.0)
    } else if t < ramp {
        poly_jet(&SMOOTHSTEP_INTEGRAL, t / ramp, 1.0 / ramp).scale(w * ramp)
    } else {
        Jet([w * (t - 0.5 * ramp), w, 0.0, 0.0, 0.0])
    }
}
