//! Lock-step batches: independent runs of a control law advanced together, one run per lane of
//! a SIMD lane scalar ([`crate::scalar::F64x4`], [`crate::scalar::F32x8`]). A law is its
//! [`LaneLaw`] kernel — the code the scalar controller runs at width 1 — instantiated at the lane
//! type, so each lane reproduces the scalar run bit for bit (tested here and in `quadctl-sim`).
//! [`tick_lanes`] is [`crate::Sampled::step`] for every lane at once.

pub mod ofb;

pub use ofb::{BatchError, OfbBatch, compatible};

use crate::controller::{Command, LaneLaw, LaneState, PerLane};
use crate::error::ControlError;
use crate::scalar::{Lane, Mask, all, c, gather};

/// The most lanes a lane scalar has (`F32x8`).
pub const MAX_LANES: usize = 8;

/// A scalar law that flies in a lock-step batch: its lane kernel at any lane scalar (at `T`,
/// the kernel its own controller runs) and how a batch gathers it from its runs' laws.
pub trait Batched<T: crate::Real>: Copy {
    /// The lane kernel at the lane scalar `S`.
    type Lanes<S: Lane>: Copy;
    /// The configuration key of a setting that `laws` differ in and that a batch shares (a
    /// switching kind, the NN's `V̄`), if any.
    fn differ(laws: &[Self]) -> Option<&'static str>;
    /// One lane per run (`laws[l]` in lane `l`; a shorter slice repeats its last entry), of
    /// runs that do not [`differ`](Batched::differ).
    fn gather<S: Lane + nalgebra::SimdValue<Element = T>>(laws: &[Self]) -> Self::Lanes<S>;
}

impl<T: crate::Real> Batched<T> for crate::ofb::Xian2015Ofb<T> {
    type Lanes<S: Lane> = crate::ofb::Xian2015Params<S>;
    fn differ(laws: &[Self]) -> Option<&'static str> {
        laws.iter()
            .find_map(|l| compatible(&laws[0], l).err().map(|e| e.field()))
    }
    fn gather<S: Lane + nalgebra::SimdValue<Element = T>>(laws: &[Self]) -> Self::Lanes<S> {
        let p: [crate::ofb::Xian2015Params<T>; MAX_LANES] =
            core::array::from_fn(|l| *laws[l.min(laws.len() - 1)].params());
        crate::ofb::Xian2015Params::gather(&p[..S::LANES])
    }
}

/// One tick of every lane: the command held until the next tick, diagnostics, held terms and
/// the error of each lane whose tick failed (its state is then left as it was).
#[derive(Clone, Copy, Debug)]
pub struct LaneTick<S, D, H> {
    /// Every lane's command (N, N·m), to hold until the next tick.
    pub command: Command<S>,
    /// Every lane's diagnostics of the tick's first evaluation.
    pub diag: D,
    /// Every lane's held terms of the tick.
    pub hold: H,
    /// Lane `l`'s error (lanes past `S::LANES` are `None`).
    pub error: [Option<ControlError>; MAX_LANES],
}

impl<S: Lane, D: PerLane<S>, H: PerLane<S>> LaneTick<S, D, H> {
    /// Lane `l` as the scalar tick's command, diagnostics and held terms.
    #[inline(always)]
    pub fn lane(&self, l: usize) -> (Command<S::Element>, D::Scalar, H::Scalar) {
        (self.command.lane(l), self.diag.lane(l), self.hold.lane(l))
    }
}

/// One sampled-data tick of period `h` of every lane of `law` ([`crate::Sampled::step`] per
/// lane, same operations in the same order): from the prepared input terms `pre` (with `ok`,
/// the lanes whose input guards pass), the held terms, the command of the current state, then
/// one RK4 step of the state with the input held. Each lane's first failed check, in the scalar
/// order (input, then stages 1–4), is its error, and a failed lane keeps its state. Lanes set in
/// `dead` are computed but neither reported nor advanced.
#[inline(always)]
pub fn tick_lanes<S: Lane, L: LaneLaw<S>>(
    law: &L,
    x: &mut L::State,
    pre: &L::Prepared,
    ok: Mask<S>,
    h: S,
    dead: &[bool],
) -> LaneTick<S, L::Diag, L::Hold> {
    let (mut d, mut xs, mut next) = (*x, *x, *x);
    let tick = tick_lanes_to(law, x, &mut d, &mut xs, &mut next, pre, ok, h, dead);
    *x = next;
    tick
}

/// [`tick_lanes`] from `x` into `next` (the state after the tick: advanced lanes' new values,
/// failed and dead lanes' values of `x`), with `d` and `xs` as the stages' scratch (derivative,
/// argument): the lock-step engine keeps the buffers and swaps `x` and `next` instead of
/// copying a batch's state (over 1 KB) four times a tick. No buffer's content on entry is read
/// (every stage writes every component of `d`, each stage's argument every component of `xs`,
/// and the step every component of `next`), so the result is the same bits as [`tick_lanes`].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn tick_lanes_to<S: Lane, L: LaneLaw<S>>(
    law: &L,
    x: &L::State,
    d: &mut L::State,
    xs: &mut L::State,
    next: &mut L::State,
    pre: &L::Prepared,
    ok: Mask<S>,
    h: S,
    dead: &[bool],
) -> LaneTick<S, L::Diag, L::Hold> {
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
    note(ok, &|l| law.prepare_error(pre, l));
    let hold = law.hold(x, pre);
    let e1 = law.held_tick(
        x,
        pre,
        &hold,
        h,
        d,
        xs,
        next,
        #[inline(always)]
        |st| note(st.ok(), &|l| law.stage_error(st, l)),
    );
    let mut error = [None; MAX_LANES];
    for l in 0..S::LANES {
        if !dead[l] {
            error[l] = err[l];
        }
    }
    let advance = |l: usize| err[l].is_none() && !dead[l];
    if !(0..S::LANES).all(advance) {
        let m: Mask<S> =
            gather::<S>(|l| if advance(l) { c(1.0) } else { c(0.0) }).simd_gt(S::zero());
        *next = L::State::select(next, m, x);
    }
    LaneTick {
        command: e1.command,
        diag: e1.diag,
        hold,
        error,
    }
}
