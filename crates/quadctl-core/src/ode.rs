//! The one operation an explicit fixed-step integrator needs from a state.

use crate::quat::Quat;
use crate::scalar::{Real, c};
use nalgebra::SMatrix;

/// A state that can be advanced as `x + k·dx` (the derivative has the same type).
pub trait OdeState<T: Real>: Copy {
    /// Returns `self + k · d`.
    fn add_scaled(&self, k: T, d: &Self) -> Self;
}

/// The state of a stateless law.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stateless;

impl<T: Real> OdeState<T> for Stateless {
    #[inline]
    fn add_scaled(&self, _: T, _: &Self) -> Self {
        Stateless
    }
}

impl<T: Real> OdeState<T> for T {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        *self + k * *d
    }
}

impl<T: Real, const R: usize, const C: usize> OdeState<T> for SMatrix<T, R, C> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        self + d * k
    }
}

impl<T: Real> OdeState<T> for Quat<T> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Quat::add_scaled(self, k, d)
    }
}

/// Classical RK4 combination `x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
#[inline]
pub fn rk4_combine<T: Real, S: OdeState<T>>(x: &S, h: T, k: [&S; 4]) -> S {
    let h6 = h / c::<T>(6.0);
    let h3 = h / c::<T>(3.0);
    x.add_scaled(h6, k[0])
        .add_scaled(h3, k[1])
        .add_scaled(h3, k[2])
        .add_scaled(h6, k[3])
}
