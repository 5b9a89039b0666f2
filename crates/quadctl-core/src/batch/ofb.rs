//! The paper's controller ([`crate::ofb::Xian2015Ofb`]) for lock-step runs, one per lane of the
//! lane scalar `S` ([`F64x4`](crate::scalar::F64x4), [`F32x8`](crate::scalar::F32x8)): one
//! discrete-time tick ([`crate::Sampled::step`]) of every lane at once. The law is the same
//! kernel the scalar controller runs (the [`crate::controller::LaneLaw`] of [`Xian2015Params`]);
//! this module only gathers parameters, shares the NN hidden layer σ(V̄ᵀχ) of (37) (the lanes
//! share the reference) and turns failed masks into per-lane errors in the scalar order.

use super::{LaneTick, MAX_LANES, tick_lanes};
use crate::ofb::params::NN_HIDDEN;
use crate::ofb::{
    OfbDiag, OfbInput, OfbPrepared, OfbState, OutputMeasurement, SwitchHold, TrackingReference,
    Xian2015Ofb, Xian2015Params,
};
use crate::scalar::{Lane, Mask};

/// Why runs cannot share a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BatchError {
    #[error("lanes differ in {0}, which a batch shares")]
    /// The lanes differ in a setting a batch shares; the value is its configuration key.
    Differ(&'static str),
}

impl BatchError {
    /// The configuration key the lanes differ in.
    pub fn field(&self) -> &'static str {
        match self {
            BatchError::Differ(f) => f,
        }
    }
}

/// Whether two controllers can share a batch: the switching kinds, `nn_enabled` and `V̄`
/// are shared; everything else may differ per lane.
pub fn compatible<T: crate::Real>(
    a: &Xian2015Ofb<T>,
    b: &Xian2015Ofb<T>,
) -> Result<(), BatchError> {
    let (a, b) = (a.params(), b.params());
    if !a.attitude_switch.same_kind(&b.attitude_switch) {
        return Err(BatchError::Differ("controller.attitude_switch"));
    }
    if !a.altitude_switch.same_kind(&b.altitude_switch) {
        return Err(BatchError::Differ("controller.altitude_switch"));
    }
    if a.nn_enabled != b.nn_enabled {
        return Err(BatchError::Differ("controller.nn_enabled"));
    }
    if a.vbar != b.vbar {
        return Err(BatchError::Differ("controller.vbar"));
    }
    Ok(())
}

/// `S::LANES` copies of the paper's controller, ticking together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbBatch<S: Lane> {
    /// Lane 0's parameters: what the lanes share (`V̄`, `nn_enabled`) at the scalar type.
    lane0: Xian2015Params<S::Element>,
    p: Xian2015Params<S>,
}

impl<S: Lane> OfbBatch<S> {
    /// Gathers up to `S::LANES` validated controllers that are pairwise [`compatible`] (fewer
    /// fill the remaining lanes with copies of the last).
    pub fn new(c: &[Xian2015Ofb<S::Element>]) -> Result<Self, BatchError> {
        assert!(
            !c.is_empty() && c.len() <= S::LANES,
            "one to S::LANES controllers"
        );
        for ci in c {
            compatible(&c[0], ci)?;
        }
        let params: [Xian2015Params<S::Element>; MAX_LANES] =
            core::array::from_fn(|l| *c[l.min(c.len() - 1)].params());
        Ok(Self {
            lane0: params[0],
            p: Xian2015Params::gather(&params[..S::LANES]),
        })
    }

    /// The gathered parameters (the lane kernel).
    pub fn params(&self) -> &Xian2015Params<S> {
        &self.p
    }

    /// The kernel's prepared terms for every lane, with the NN hidden layer σ(V̄ᵀχ) of (37)
    /// computed once for the shared reference `r`.
    #[inline(always)]
    pub fn prepare(
        &self,
        m: &OutputMeasurement<S>,
        r: &TrackingReference<S::Element>,
    ) -> (OfbPrepared<S>, Mask<S>) {
        self.prepare_sigma(m, r, &self.hidden(r))
    }

    /// What the lanes share, at the scalar type (`V̄`, `nn_enabled`: σ of (37) is a function of
    /// these and the reference alone).
    pub fn shared(&self) -> &Xian2015Params<S::Element> {
        &self.lane0
    }

    /// The NN hidden layer σ(V̄ᵀχ) of (37) at the shared reference `r`.
    #[inline(always)]
    pub fn hidden(
        &self,
        r: &TrackingReference<S::Element>,
    ) -> nalgebra::SVector<S::Element, NN_HIDDEN> {
        self.lane0.hidden(r)
    }

    /// [`OfbBatch::prepare`] with σ given (it must be [`OfbBatch::hidden`] of `r`; a caller
    /// that has it from another batch at the same reference need not compute it again).
    #[inline(always)]
    pub fn prepare_sigma(
        &self,
        m: &OutputMeasurement<S>,
        r: &TrackingReference<S::Element>,
        sigma: &nalgebra::SVector<S::Element, NN_HIDDEN>,
    ) -> (OfbPrepared<S>, Mask<S>) {
        let input = OfbInput {
            meas: *m,
            reference: r.map(S::splat),
        };
        self.p.prepare_with(&input, sigma.map(S::splat))
    }

    /// One tick of period `dt_s` for every lane ([`crate::Sampled::step`] per lane): the command
    /// of the current state with the measurement held, then one RK4 step of the state. Lanes
    /// set in `dead` are computed but neither reported nor advanced.
    #[inline(always)]
    pub fn tick(
        &self,
        x: &mut OfbState<S>,
        m: &OutputMeasurement<S>,
        r: &TrackingReference<S::Element>,
        dt_s: S::Element,
        dead: &[bool],
    ) -> LaneTick<S, OfbDiag<S>, SwitchHold<S>> {
        let (pre, ok) = self.prepare(m, r);
        tick_lanes(&self.p, x, &pre, ok, S::splat(dt_s), dead)
    }
}
