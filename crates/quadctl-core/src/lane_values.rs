//! Values with one copy per lane of a lane scalar ([`PerLane`]: a law's state, held terms and
//! diagnostics in a lock-step batch), a state's per-lane select and splat ([`LaneState`]), and the
//! gather of per-run states into lanes ([`gather_state`]).

use nalgebra::Vector3;

use crate::ode::OdeState;
use crate::scalar::{Lane, Mask, lane};

/// A value with one copy per lane of `S` whose lane `l` can be read out at the scalar type (the
/// law's state, diagnostics and held terms in a lock-step batch).
pub trait PerLane<S: Lane>: Copy {
    /// The value of one lane.
    type Scalar: Copy;
    /// Lane `l`.
    fn lane(&self, l: usize) -> Self::Scalar;
}

/// A law's state in a lock-step batch: per-lane values that a failed lane keeps
/// ([`LaneState::select`]).
pub trait LaneState<S: Lane>: OdeState<S> + PerLane<S> {
    /// Per lane: `self` where `m` is set, `other` elsewhere.
    fn select(&self, m: Mask<S>, other: &Self) -> Self;
    /// `x` in every lane.
    fn splat(x: &Self::Scalar) -> Self;
}

/// One lane per run: lane `l` is `x[l]` (a shorter slice repeats its last entry).
pub fn gather_state<S: Lane, X: LaneState<S>>(x: &[X::Scalar]) -> X {
    let mut o = X::splat(&x[0]);
    for l in 1..S::LANES {
        let only_l: Mask<S> = crate::scalar::gather::<S>(|i| {
            if i == l {
                crate::scalar::c(1.0)
            } else {
                crate::scalar::c(0.0)
            }
        })
        .simd_gt(S::zero());
        o = X::splat(&x[l.min(x.len() - 1)]).select(only_l, &o);
    }
    o
}

impl<S: Lane> PerLane<S> for () {
    type Scalar = ();
    fn lane(&self, _: usize) {}
}

impl<S: Lane> PerLane<S> for crate::ode::Stateless {
    type Scalar = crate::ode::Stateless;
    fn lane(&self, _: usize) -> Self::Scalar {
        crate::ode::Stateless
    }
}

impl<S: Lane> LaneState<S> for crate::ode::Stateless {
    fn select(&self, _: Mask<S>, _: &Self) -> Self {
        crate::ode::Stateless
    }
    fn splat(_: &Self::Scalar) -> Self {
        crate::ode::Stateless
    }
}

impl<S: Lane> PerLane<S> for Vector3<S> {
    type Scalar = Vector3<S::Element>;
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        self.map(|x| lane(x, l))
    }
}

impl<S: Lane> LaneState<S> for Vector3<S> {
    #[inline(always)]
    fn select(&self, m: Mask<S>, other: &Self) -> Self {
        self.zip_map(other, |a, b| a.select(m, b))
    }
    fn splat(x: &Vector3<S::Element>) -> Self {
        x.map(S::splat)
    }
}
