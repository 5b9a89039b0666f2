//! The paper's controller ([`crate::ofb::Xian2015Ofb`]) for lock-step runs, one per lane of the
//! lane scalar `S` ([`F64x4`](crate::scalar::F64x4), [`F32x8`](crate::scalar::F32x8)): one
//! discrete-time tick ([`crate::Sampled::step`]) of every lane at once. The law is the same
//! kernel the scalar controller runs ([`Xian2015Params::prepare`], [`Xian2015Params::stage`]);
//! this module only gathers parameters, shares the NN hidden layer σ(V̄ᵀχ) of (37) (the lanes
//! share the reference) and turns failed masks into per-lane errors in the scalar order.

use core::convert::Infallible;

use crate::controller::Command;
use crate::error::ControlError;
use crate::ode::rk4_step_in_place;
use crate::ofb::{
    OfbDiag, OfbInput, OfbState, OutputMeasurement, SwitchHold, TrackingReference, Xian2015Ofb,
    Xian2015Params,
};
use crate::scalar::{Lane, Mask, all, c, gather, lane};

/// The most lanes a lane scalar has (`F32x8`).
pub const MAX_LANES: usize = 8;

/// Why runs cannot share a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BatchError {
    #[error("lanes differ in {0}, which a batch shares")]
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

/// One tick of every lane: the command held until the next tick, diagnostics, held signs and
/// the error of each lane whose tick failed (its state is then left as it was).
#[derive(Clone, Copy, Debug)]
pub struct TickL<S> {
    pub command: Command<S>,
    pub diag: OfbDiag<S>,
    pub hold: SwitchHold<S>,
    /// Lane `l`'s error (lanes past `S::LANES` are `None`).
    pub error: [Option<ControlError>; MAX_LANES],
}

/// One lane of a [`TickL`]: the scalar tick's command, diagnostics and held terms.
pub type LaneTick<T> = (Command<T>, OfbDiag<T>, SwitchHold<T>);

impl<S: Lane> TickL<S> {
    /// Lane `l` as the scalar tick's command, diagnostics and held terms.
    pub fn lane(
        &self,
        l: usize,
    ) -> LaneTick<S::Element> {
        let f = |x: S| lane(x, l);
        (self.command.map(f), self.diag.map(f), self.hold.map(f))
    }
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
    ) -> TickL<S> {
        let p = &self.p;
        let mut err: [Option<ControlError>; MAX_LANES] = [None; MAX_LANES];
        let mut note = |ok: Mask<S>, e: &dyn Fn(usize) -> Option<ControlError>| {
            if !all(ok) {
                for (l, slot) in err.iter_mut().enumerate().take(S::LANES) {
                    if slot.is_none() {
                        *slot = e(l);
                    }
                }
            }
        };
        // The shared reference: σ once for the batch, then splat.
        let sigma = self.lane0.hidden(r).map(S::splat);
        let input = OfbInput {
            meas: *m,
            reference: r.map(S::splat),
        };
        let (pre, ok) = p.prepare(&input, sigma);
        note(ok, &|l| pre.lane_error(&p.guards, l));
        let hold = p.hold(x, &pre);
        // RK4 of the state with the input held (the scalar `rk4_step`, in place); stage errors
        // in the scalar order.
        let mut d = *x; // k1, then each stage's derivative
        let e1 = p.stage(x, &pre, &hold, &mut d);
        note(e1.ok(), &|l| e1.lane_error(l));
        let mut next = *x;
        let Ok(()) = rk4_step_in_place(
            x,
            S::splat(dt_s),
            &mut d,
            &mut next,
            #[inline(always)]
            |_, xs, d| {
                let st = p.stage(xs, &pre, &hold, d);
                note(st.ok(), &|l| st.lane_error(l));
                Ok::<(), Infallible>(())
            },
        );
        let mut error = [None; MAX_LANES];
        for l in 0..S::LANES {
            if !dead[l] {
                error[l] = err[l];
            }
        }
        let advance = |l: usize| err[l].is_none() && !dead[l];
        if (0..S::LANES).all(advance) {
            *x = next;
        } else {
            let m: Mask<S> =
                gather::<S>(|l| if advance(l) { c(1.0) } else { c(0.0) }).simd_gt(S::zero());
            *x = next.select(m, x);
        }
        TickL {
            command: e1.command,
            diag: e1.diag,
            hold,
            error,
        }
    }
}
