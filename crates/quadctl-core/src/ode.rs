//! The classical RK4 step, written once: every integrator in quadctl (the simulator's joint
//! state, [`Sampled`](crate::Sampled)'s controller state, the lock-step batches, `q_d` of (7) in
//! `quadctl check`) calls [`rk4_step`] or [`rk4_step_in_place`] with its own stage derivative,
//! as `ode_solvers`' `System` does: the stepper owns the stage loop, the caller the model.

use crate::quat::Quat;
use crate::scalar::{Lane, c};
use nalgebra::SMatrix;

/// A state that can be advanced as `x + k·dx` (the derivative has the same type).
pub trait OdeState<T: Lane>: Copy {
    /// Returns `self + k · d`.
    fn add_scaled(&self, k: T, d: &Self) -> Self;

    /// In place: `self ← x + k · d`, with [`add_scaled`](Self::add_scaled)'s arithmetic. Large
    /// states (the lock-step batches) override it to avoid the temporary.
    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: T, d: &Self) {
        *self = x.add_scaled(k, d);
    }

    /// In place: `self ← self + k · d`, with [`add_scaled`](Self::add_scaled)'s arithmetic.
    #[inline(always)]
    fn axpy(&mut self, k: T, d: &Self) {
        *self = self.add_scaled(k, d);
    }
}

/// The state of a stateless law.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stateless;

impl<T: Lane> OdeState<T> for Stateless {
    #[inline]
    fn add_scaled(&self, _: T, _: &Self) -> Self {
        Stateless
    }
}

impl<T: Lane> OdeState<T> for T {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        *self + k * *d
    }
}

impl<T: Lane, const R: usize, const C: usize> OdeState<T> for SMatrix<T, R, C> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        self + d * k
    }
}

impl<T: Lane> OdeState<T> for Quat<T> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Quat::add_scaled(self, k, d)
    }
}

/// Where in the step `[t, t + h]` a stage derivative is evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Stage 1, at `t` on `x` (only asked for when the caller does not supply `k1`).
    Start,
    /// Stages 2 and 3, at `t + h/2`.
    Mid,
    /// Stage 4, at `t + h`.
    End,
}

impl Stage {
    /// The stage's time `t`, `t + h/2` or `t + h`.
    #[inline(always)]
    pub fn time<T: Lane>(self, t: T, h: T) -> T {
        match self {
            Stage::Start => t,
            Stage::Mid => t + c::<T>(0.5) * h,
            Stage::End => t + h,
        }
    }
}

/// One classical RK4 step of `ẋ = f(t, x)`: `x + h/6 (k1 + 2 k2 + 2 k3 + k4)`.
///
/// `f(stage, x_s)` returns the derivative at the stage's state `x_s` (and the stage's time, see
/// [`Stage::time`]); its first error ends the step. `k1`, when the caller already evaluated the
/// derivative at the step start (e.g. for the command it logs), is used instead of asking `f`
/// for [`Stage::Start`]. Arithmetic order (the bits of every run depend on it): stage states
/// `x + (h/2)·k1`, `x + (h/2)·k2`, `x + h·k3`; the result accumulated left to right,
/// `(((x + (h/6)·k1) + (h/3)·k2) + (h/3)·k3) + (h/6)·k4`.
///
/// Hot loops mark the stage closure `#[inline(always)]`: an outlined closure is a call per
/// stage, and one defined outside the batch engine's AVX2 function is compiled without AVX2
/// (measured: the lock-step campaign 10–20 % slower).
///
/// ```
/// use core::convert::Infallible;
/// use quadctl_core::ode::{Stage, rk4_step};
///
/// // ẋ = −x from x(0) = 1: one step is the 4th-order Taylor polynomial of e^(−h).
/// let h = 0.1_f64;
/// let Ok(x1) = rk4_step(&1.0_f64, h, None, |_, x| Ok::<_, Infallible>(-*x));
/// let taylor = 1.0 - h + h * h / 2.0 - h.powi(3) / 6.0 + h.powi(4) / 24.0;
/// assert!((x1 - taylor).abs() < 1e-15);
/// assert!((x1 - (-h).exp()).abs() < 1e-7);
///
/// // The first stage error ends the step.
/// let r = rk4_step(&1.0_f64, h, Some(-1.0), |s, x| match s {
///     Stage::End => Err("stage 4"),
///     _ => Ok(-*x),
/// });
/// assert_eq!(r, Err("stage 4"));
/// ```
#[inline(always)]
pub fn rk4_step<T: Lane, S: OdeState<T>, E>(
    x: &S,
    h: T,
    k1: Option<S>,
    mut f: impl FnMut(Stage, &S) -> Result<S, E>,
) -> Result<S, E> {
    let Rk4Weights {
        half,
        sixth: h6,
        third: h3,
    } = rk4_weights(h);
    let mut d = match k1 {
        Some(k) => k,
        None => f(Stage::Start, x)?,
    };
    let mut next = x.add_scaled(h6, &d);
    d = f(Stage::Mid, &x.add_scaled(half, &d))?;
    next = next.add_scaled(h3, &d);
    d = f(Stage::Mid, &x.add_scaled(half, &d))?;
    next = next.add_scaled(h3, &d);
    d = f(Stage::End, &x.add_scaled(h, &d))?;
    Ok(next.add_scaled(h6, &d))
}

/// The weights of a classical RK4 step of `h`: `h/2` (the midpoints' argument), `h/6` and `h/3`
/// (the stages' weights), as [`rk4_step`] and [`rk4_step_in_place`] use them.
#[derive(Clone, Copy, Debug)]
pub struct Rk4Weights<T> {
    /// `h/2`.
    pub half: T,
    /// `h/6`.
    pub sixth: T,
    /// `h/3`.
    pub third: T,
}

/// [`Rk4Weights`] of a step of `h`.
#[inline(always)]
pub fn rk4_weights<T: Lane>(h: T) -> Rk4Weights<T> {
    Rk4Weights {
        half: h * c::<T>(0.5),
        sixth: h / c::<T>(6.0),
        third: h / c::<T>(3.0),
    }
}

/// [`rk4_step`] in place, for states too large to pass around by value (the lock-step batches):
/// `d` holds `k1` on entry and is the scratch each stage `f(stage, x_s, d)` overwrites with its
/// derivative; `xs` is the scratch of the stages' arguments; the step's result is written to
/// `next` (neither `xs`'s nor `next`'s content on entry is read). The same operations in the
/// same order as [`rk4_step`] (with the default [`OdeState`] methods it computes the same
/// values; tested).
#[inline(always)]
pub fn rk4_step_in_place<T: Lane, S: OdeState<T>, E>(
    x: &S,
    h: T,
    d: &mut S,
    xs: &mut S,
    next: &mut S,
    mut f: impl FnMut(Stage, &S, &mut S) -> Result<(), E>,
) -> Result<(), E> {
    let Rk4Weights {
        half,
        sixth: h6,
        third: h3,
    } = rk4_weights(h);
    next.set_scaled(x, h6, d);
    xs.set_scaled(x, half, d);
    f(Stage::Mid, xs, d)?;
    next.axpy(h3, d);
    xs.set_scaled(x, half, d);
    f(Stage::Mid, xs, d)?;
    next.axpy(h3, d);
    xs.set_scaled(x, h, d);
    f(Stage::End, xs, d)?;
    next.axpy(h6, d);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::convert::Infallible;
    use nalgebra::Vector3;

    /// A nonlinear, time-varying field whose stages all differ.
    fn f(s: Stage, t: f64, h: f64, x: &Vector3<f64>) -> Vector3<f64> {
        let t = s.time(t, h);
        Vector3::new(x.y * x.z + t.sin(), -x.x * x.z, x.x * x.y - 0.3 * x.z)
    }

    #[test]
    fn both_forms_compute_the_textbook_step_bit_for_bit() {
        let (t, h) = (0.37, 1e-2);
        let x = Vector3::new(0.3, -1.1, 2.5);
        // The textbook formula, written out.
        let k1 = f(Stage::Start, t, h, &x);
        let k2 = f(Stage::Mid, t, h, &(x + k1 * (h * 0.5)));
        let k3 = f(Stage::Mid, t, h, &(x + k2 * (h * 0.5)));
        let k4 = f(Stage::End, t, h, &(x + k3 * h));
        let want = x + k1 * (h / 6.0) + k2 * (h / 3.0) + k3 * (h / 3.0) + k4 * (h / 6.0);
        let Ok(a) = rk4_step(&x, h, None, |s, x| Ok::<_, Infallible>(f(s, t, h, x)));
        let Ok(b) = rk4_step(&x, h, Some(k1), |s, x| Ok::<_, Infallible>(f(s, t, h, x)));
        let (mut d, mut xs, mut c) = (k1, Vector3::repeat(f64::NAN), Vector3::repeat(f64::NAN));
        let Ok(()) = rk4_step_in_place(&x, h, &mut d, &mut xs, &mut c, |s, x, d| {
            *d = f(s, t, h, x);
            Ok::<_, Infallible>(())
        });
        for v in [a, b, c] {
            assert_eq!(v.map(f64::to_bits), want.map(f64::to_bits));
        }
    }

    #[test]
    fn the_first_stage_error_ends_the_step() {
        let mut calls = 0;
        let r: Result<f64, Stage> = rk4_step(&1.0, 0.1, Some(1.0), |s, x| {
            calls += 1;
            if s == Stage::Mid && calls == 2 {
                Err(s)
            } else {
                Ok(*x)
            }
        });
        assert_eq!((r, calls), (Err(Stage::Mid), 2));
    }
}
