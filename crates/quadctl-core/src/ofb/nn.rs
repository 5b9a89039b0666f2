//! The NN feed-forward term (36)–(38) with errata R4–R8, and the two forms a law state holds
//! `Ŵ` in ([`Weights`]: the matrix; [`TickWeights`] over one sampled tick).

use nalgebra::{SMatrix, SVector, Vector3};

use super::params::{NN_HIDDEN, NN_INPUTS};
use crate::quat::Quat;
use crate::scalar::{Lane, sat, v3};

/// `χ = [1, q_dᵀ, ω_dᵀ, ω̇_dᵀ]ᵀ` (R4: 11 entries in this order).
#[inline]
pub fn input<T: Lane>(
    q_d: &Quat<T>,
    omega_d: &Vector3<T>,
    omega_d_dot: &Vector3<T>,
) -> SVector<T, NN_INPUTS> {
    let a = [
        T::one(),
        q_d.w,
        q_d.v.x,
        q_d.v.y,
        q_d.v.z,
        omega_d.x,
        omega_d.y,
        omega_d.z,
        omega_d_dot.x,
        omega_d_dot.y,
        omega_d_dot.z,
    ];
    SVector::from_fn(|i, _| a[i])
}

/// `σ(V̄ᵀχ)` with the standard logistic `σ(a) = 1/(1 + e^{−a})` (R5).
///
/// `V̄ᵀχ` is written out column by column in nalgebra's order for length 11 (`tr_mul`: eight
/// accumulators pairwise, then the tail), without nalgebra's `0 +` starts: those differ from the
/// sum only in the sign of a zero pre-activation, and `σ(+0) = σ(−0) = ½`.
#[inline(always)]
pub fn hidden<T: Lane>(
    vbar: &SMatrix<T, NN_INPUTS, NN_HIDDEN>,
    chi: &SVector<T, NN_INPUTS>,
) -> SVector<T, NN_HIDDEN> {
    #[inline(always)]
    fn col<T: Lane>(
        v: &SMatrix<T, NN_INPUTS, NN_HIDDEN>,
        x: &SVector<T, NN_INPUTS>,
        j: usize,
    ) -> T {
        let p = |i: usize| v[(i, j)] * x[i];
        let mut res = p(0) + p(4);
        res += p(1) + p(5);
        res += p(2) + p(6);
        res += p(3) + p(7);
        res += p(8);
        res += p(9);
        res + p(10)
    }
    // In passes (pre-activations, `exp`, quotients), not unit by unit: every register is
    // caller-saved, so a call between two units' arithmetic spills and reloads `χ`.
    let mut e = [T::zero(); NN_HIDDEN];
    for (j, e) in e.iter_mut().enumerate() {
        *e = -col(vbar, chi, j);
    }
    for e in e.iter_mut() {
        *e = crate::elementary::exp(*e);
    }
    SVector::from_fn(|j, _| T::one() / (T::one() + e[j]))
}

/// `Ŵ̇ = −ε1 Ŵ + T σ sat(e_v + ξ1)ᵀ` of (38), with `T` diagonal.
#[inline(always)]
pub fn weight_rate<T: Lane>(
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    sigma: &SVector<T, NN_HIDDEN>,
    gain: &SVector<T, NN_HIDDEN>,
    eps1: T,
    e_v_plus_xi1: &Vector3<T>,
) -> SMatrix<T, NN_HIDDEN, 3> {
    let mut out = *w_hat;
    weight_rate_into(
        &mut out,
        w_hat,
        &sigma.component_mul(gain),
        eps1,
        e_v_plus_xi1,
    );
    out
}

/// [`weight_rate`] written into `out` element by element, `(T σ)_i sat(·)_j − Ŵ_ij ε1`, from
/// `t_sigma = T σ` (the same at every stage of a tick; no temporaries: a lane batch's `Ŵ` is 30
/// lane values).
#[inline(always)]
pub fn weight_rate_into<T: Lane>(
    out: &mut SMatrix<T, NN_HIDDEN, 3>,
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    t_sigma: &SVector<T, NN_HIDDEN>,
    eps1: T,
    e_v_plus_xi1: &Vector3<T>,
) {
    let right = v3(|j| sat(e_v_plus_xi1[j]));
    // On local copies: the compiler cannot tell that `out` is not `w_hat` or `t_sigma` once
    // inlined into the engine, and leaves the loop scalar.
    let (w, ts) = (*w_hat, *t_sigma);
    let mut o = w;
    for j in 0..3 {
        for i in 0..NN_HIDDEN {
            o[(i, j)] = ts[i] * right[j] - w[(i, j)] * eps1;
        }
    }
    *out = o;
}

/// `n̂ = Ŵᵀσ` of (37), each column's dot product in nalgebra's order for length 10 (eight
/// accumulators pairwise, then the tail), written out so that it inlines at any lane width.
/// nalgebra starts each accumulator at +0; `0 + p` differs from `p` only in the sign of a zero,
/// which the following `res += …` erases, so the `0 +` is left out.
#[inline(always)]
pub fn output<T: Lane>(
    w_hat: &SMatrix<T, NN_HIDDEN, 3>,
    sigma: &SVector<T, NN_HIDDEN>,
) -> Vector3<T> {
    #[inline(always)]
    fn col<T: Lane>(w: &SMatrix<T, NN_HIDDEN, 3>, s: &SVector<T, NN_HIDDEN>, j: usize) -> T {
        let mut res = T::zero();
        res += w[(0, j)] * s[0] + w[(4, j)] * s[4];
        res += w[(1, j)] * s[1] + w[(5, j)] * s[5];
        res += w[(2, j)] * s[2] + w[(6, j)] * s[6];
        res += w[(3, j)] * s[3] + w[(7, j)] * s[7];
        res += w[(8, j)] * s[8];
        res + w[(9, j)] * s[9]
    }
    Vector3::new(
        col(w_hat, sigma, 0),
        col(w_hat, sigma, 1),
        col(w_hat, sigma, 2),
    )
}

/// How a law state holds `Ŵ` of (37): the matrix itself ([`SMatrix`]), or, over one sampled
/// tick, [`TickWeights`] relative to the weights at the tick's start. The law's stage is written
/// once over this trait ([`crate::ofb::Xian2015Params`]), so both forms run the same (38).
pub trait Weights<S: Lane>: Copy {
    /// What the form is relative to (nothing for the matrix; [`TickBasis`] for the tick's).
    type Basis: Copy;
    /// Weights that stay zero (`Ŵ̇` with the NN disabled).
    fn zero() -> Self;
    /// `Ŵ̇ = −ε1 Ŵ + T σ sat(e_v + ξ1)ᵀ` of (38), written to `out`, from `t_sigma = T σ`.
    fn rate_into(
        &self,
        out: &mut Self,
        basis: &Self::Basis,
        t_sigma: &SVector<S, NN_HIDDEN>,
        eps1: S,
        e_v_plus_xi1: &Vector3<S>,
    );
    /// `n̂ = Ŵᵀσ` of (37).
    fn output(&self, basis: &Self::Basis, sigma: &SVector<S, NN_HIDDEN>) -> Vector3<S>;
    /// A sum of the numbers the weights are made of: finite when they all are.
    fn finiteness_sum(&self, basis: &Self::Basis) -> S;
    /// `self ← x + k·d` (an RK4 stage argument).
    fn set_scaled(&mut self, x: &Self, k: S, d: &Self);
    /// `self ← self + k·d` (the RK4 sum).
    fn axpy(&mut self, k: S, d: &Self);
}

impl<S: Lane> Weights<S> for SMatrix<S, NN_HIDDEN, 3> {
    type Basis = ();

    #[inline(always)]
    fn zero() -> Self {
        SMatrix::zeros()
    }

    #[inline(always)]
    fn rate_into(
        &self,
        out: &mut Self,
        _: &(),
        t_sigma: &SVector<S, NN_HIDDEN>,
        eps1: S,
        e_v_plus_xi1: &Vector3<S>,
    ) {
        weight_rate_into(out, self, t_sigma, eps1, e_v_plus_xi1);
    }

    #[inline(always)]
    fn output(&self, _: &(), sigma: &SVector<S, NN_HIDDEN>) -> Vector3<S> {
        output(self, sigma)
    }

    #[inline(always)]
    fn finiteness_sum(&self, _: &()) -> S {
        self.as_slice().iter().fold(S::zero(), |a, b| a + *b)
    }

    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: S, d: &Self) {
        // On local copies, as in `weight_rate_into`.
        let (x, d) = (*x, *d);
        let mut o = x;
        for ((o, x), d) in o
            .as_mut_slice()
            .iter_mut()
            .zip(x.as_slice())
            .zip(d.as_slice())
        {
            *o = *x + *d * k;
        }
        *self = o;
    }

    #[inline(always)]
    fn axpy(&mut self, k: S, d: &Self) {
        let (d, mut o) = (*d, *self);
        for (o, d) in o.as_mut_slice().iter_mut().zip(d.as_slice()) {
            *o += *d * k;
        }
        *self = o;
    }
}

/// `Ŵ` over one sampled tick, as `a Ŵ0 + (Tσ) bᵀ` with `Ŵ0` the weights at the tick's start.
///
/// Over a tick the input is held, so `σ` and `Tσ` are constants, and (38) is linear in `Ŵ`
/// with the rank-one forcing `Tσ sat(·)ᵀ`: if `Ŵ = a Ŵ0 + Tσ bᵀ`, then
/// `Ŵ̇ = (−ε1 a) Ŵ0 + Tσ (sat(·) − ε1 b)ᵀ` has the same form, and so has every RK4 stage
/// argument and sum of such terms. The step then carries 4 numbers per stage instead of 30,
/// and `n̂ = Ŵᵀσ = a Ŵ0ᵀσ + b (Tσ)ᵀσ` costs 3 products instead of a 10×3 product. It is the
/// same RK4 step in exact arithmetic; the rounding differs (tested against the matrix form).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickWeights<S> {
    /// The coefficient `a` of `Ŵ0`.
    pub a: S,
    /// The coefficient `b` of `Tσ`.
    pub b: Vector3<S>,
}

/// What [`TickWeights`] are relative to: the sums of `Ŵ0` and `Tσ` it needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TickBasis<S> {
    /// `Ŵ0ᵀσ` (37).
    n0: Vector3<S>,
    /// `(Tσ)ᵀσ`.
    t_sigma_sigma: S,
    /// The sums of `Ŵ0`'s and of `Tσ`'s components.
    sums: (S, S),
}

impl<S: Lane> TickWeights<S> {
    /// `Ŵ0` itself (`a = 1`, `b = 0`), and the basis of the tick from `Ŵ0`, `σ` and `Tσ`.
    #[inline(always)]
    pub fn start(
        w0: &SMatrix<S, NN_HIDDEN, 3>,
        sigma: &SVector<S, NN_HIDDEN>,
        t_sigma: &SVector<S, NN_HIDDEN>,
    ) -> (Self, TickBasis<S>) {
        let sum = |v: &[S]| v.iter().fold(S::zero(), |a, b| a + *b);
        let basis = TickBasis {
            n0: output(w0, sigma),
            t_sigma_sigma: sum(t_sigma.component_mul(sigma).as_slice()),
            sums: (w0.finiteness_sum(&()), sum(t_sigma.as_slice())),
        };
        let w = Self {
            a: S::one(),
            b: Vector3::zeros(),
        };
        (w, basis)
    }

    /// The matrix `a Ŵ0 + (Tσ) bᵀ`.
    #[inline(always)]
    pub fn matrix(
        &self,
        w0: &SMatrix<S, NN_HIDDEN, 3>,
        t_sigma: &SVector<S, NN_HIDDEN>,
    ) -> SMatrix<S, NN_HIDDEN, 3> {
        let mut w = *w0;
        for j in 0..3 {
            for i in 0..NN_HIDDEN {
                w[(i, j)] = w0[(i, j)] * self.a + t_sigma[i] * self.b[j];
            }
        }
        w
    }
}

impl<S: Lane> Weights<S> for TickWeights<S> {
    type Basis = TickBasis<S>;

    #[inline(always)]
    fn zero() -> Self {
        Self {
            a: S::zero(),
            b: Vector3::zeros(),
        }
    }

    #[inline(always)]
    fn rate_into(
        &self,
        out: &mut Self,
        _: &TickBasis<S>,
        _: &SVector<S, NN_HIDDEN>,
        eps1: S,
        e_v_plus_xi1: &Vector3<S>,
    ) {
        out.a = -(self.a * eps1);
        out.b = v3(|j| sat(e_v_plus_xi1[j]) - self.b[j] * eps1);
    }

    #[inline(always)]
    fn output(&self, basis: &TickBasis<S>, _: &SVector<S, NN_HIDDEN>) -> Vector3<S> {
        v3(|j| basis.n0[j] * self.a + self.b[j] * basis.t_sigma_sigma)
    }

    #[inline(always)]
    fn finiteness_sum(&self, basis: &TickBasis<S>) -> S {
        self.a * basis.sums.0 + basis.sums.1 * (self.b.x + self.b.y + self.b.z)
    }

    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: S, d: &Self) {
        self.a = x.a + d.a * k;
        self.b = v3(|j| x.b[j] + d.b[j] * k);
    }

    #[inline(always)]
    fn axpy(&mut self, k: S, d: &Self) {
        self.a += d.a * k;
        self.b = v3(|j| self.b[j] + d.b[j] * k);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// nalgebra's `σ(V̄ᵀχ)` unit by unit, as `hidden` was first written (with the crate's `exp`,
    /// whose accuracy `elementary`'s tests check against the platform's).
    fn reference(v: &SMatrix<f64, NN_INPUTS, NN_HIDDEN>, x: &SVector<f64, NN_INPUTS>) -> [u64; 10] {
        let s: SVector<f64, NN_HIDDEN> = v
            .tr_mul(x)
            .map(|a| 1.0 / (1.0 + crate::elementary::exp(-a)));
        core::array::from_fn(|i| s[i].to_bits())
    }

    #[test]
    fn hidden_is_nalgebras_bit_for_bit() {
        let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            // Zeros of both signs, tiny and large values among ordinary ones.
            match seed % 8 {
                0 => 0.0,
                1 => -0.0,
                2 => (seed >> 11) as f64 * 1e-320,
                3 => -((seed >> 11) as f64) * 1e-300,
                _ => ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 8.0,
            }
        };
        for _ in 0..2000 {
            let v = SMatrix::<f64, NN_INPUTS, NN_HIDDEN>::from_fn(|_, _| next());
            let mut x = SVector::<f64, NN_INPUTS>::from_fn(|_, _| next());
            x[0] = 1.0;
            let got = hidden(&v, &x);
            let got: [u64; 10] = core::array::from_fn(|i| got[i].to_bits());
            assert_eq!(got, reference(&v, &x));
        }
    }
}
