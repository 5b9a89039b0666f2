//! A law without a lane kernel of its own in a lock-step batch: its scalar [`Controller`] run
//! in each lane ([`PerLaneLaw`]). Each lane is the scalar controller's own code at the batch's
//! element type, so a lane computes bit for bit what the run computes alone (at width 1 the
//! batch is that run); the batch shares the engine's loop, observers and guards, not the SIMD
//! arithmetic. The full-pose laws (the position loop around an attitude law, SE(3), the PX4-style
//! cascade) run this way: their flat map's guards are per evaluation, which
//! [`LaneLaw::stage_error`] reports.

use crate::controller::{Command, Controller, LaneLaw, LaneStage, LaneState, PerLane};
use crate::error::ControlError;
use crate::ode::OdeState;
use crate::scalar::{Lane, Mask, c, gather, lane, mask_lane, v3};

use super::MAX_LANES;

/// One value per lane (lanes past the lane scalar's width are unused and left as they are).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lanes<X>(pub [X; MAX_LANES]);

impl<X: Copy> Lanes<X> {
    /// `x` in every lane.
    pub fn splat(x: X) -> Self {
        Lanes([x; MAX_LANES])
    }
}

impl<S: Lane, X: OdeState<S::Element>> OdeState<S> for Lanes<X> {
    #[inline]
    fn add_scaled(&self, k: S, d: &Self) -> Self {
        let mut o = *self;
        for l in 0..S::LANES {
            o.0[l] = self.0[l].add_scaled(lane(k, l), &d.0[l]);
        }
        o
    }
}

impl<S: Lane, X: Copy> PerLane<S> for Lanes<X> {
    type Scalar = X;
    #[inline]
    fn lane(&self, l: usize) -> X {
        self.0[l]
    }
}

impl<S: Lane, X: OdeState<S::Element>> LaneState<S> for Lanes<X> {
    #[inline]
    fn select(&self, m: Mask<S>, other: &Self) -> Self {
        let mut o = *other;
        for l in 0..S::LANES {
            if mask_lane(m, l) {
                o.0[l] = self.0[l];
            }
        }
        o
    }
}

/// The scalar controllers `C` of the lanes as one [`LaneLaw`] (padding lanes repeat the last
/// run's). Its input, state, held terms and diagnostics are the controllers' own, one per lane;
/// a lane whose evaluation fails carries its error in the diagnostics, and
/// [`LaneLaw::stage_error`] names it.
#[derive(Clone, Copy, Debug)]
pub struct PerLaneLaw<C> {
    laws: [C; MAX_LANES],
}

impl<C: Copy> PerLaneLaw<C> {
    /// The lanes' laws, `laws[l]` in lane `l` (the last one in the lanes past `laws.len()`);
    /// `None` without a law or with more than [`MAX_LANES`].
    pub fn new(laws: &[C]) -> Option<Self> {
        let last = *laws.last()?;
        if laws.len() > MAX_LANES {
            return None;
        }
        Some(Self {
            laws: core::array::from_fn(|l| laws.get(l).copied().unwrap_or(last)),
        })
    }

    /// Lane `l`'s law.
    pub fn law(&self, l: usize) -> &C {
        &self.laws[l]
    }
}

/// The lanes' commands `cmd[l]` as one lane value.
#[inline]
fn gather_command<S: Lane>(cmd: &[Command<S::Element>; MAX_LANES]) -> Command<S> {
    Command {
        thrust_n: gather(|l| cmd[l].thrust_n),
        torque_nm: v3(|i| gather(|l| cmd[l].torque_nm[i])),
    }
}

/// A stage whose failed lanes (`Err` diagnostics) have a non-finite state sum, so that
/// [`LaneStage::ok`] fails them and [`LaneLaw::stage_error`] is asked.
#[inline]
fn stage_of<S: Lane, D: Copy>(
    cmd: &[Command<S::Element>; MAX_LANES],
    diag: Lanes<Result<D, ControlError>>,
) -> LaneStage<S, Lanes<Result<D, ControlError>>> {
    LaneStage {
        command: gather_command(cmd),
        state_sum: gather(|l| match diag.0[l] {
            Ok(_) => c(0.0),
            Err(_) => c(f64::NAN),
        }),
        diag,
    }
}

// One lane's calls, never inlined: each is instantiated once per controller and element type
// (shared by every lane width of that element), not unrolled into the lane loops of every lane
// width and instruction set (which made the engine take minutes to compile).

#[inline(never)]
fn prepare_lane<T: crate::Real, C: Controller<T>>(
    law: &C,
    input: &C::Input,
) -> Result<C::Prepared, ControlError> {
    law.prepare(input)
}

#[inline(never)]
fn hold_lane<T: crate::Real, C: Controller<T>>(
    law: &C,
    x: &C::State,
    pre: &Result<C::Prepared, ControlError>,
) -> Option<C::Hold> {
    Some(law.hold(x, pre.as_ref().ok()?))
}

/// One lane's evaluation: command, and the diagnostics or the error; the derivative in `d`.
#[inline(never)]
fn eval_lane<T: crate::Real, C: Controller<T>>(
    law: &C,
    x: &C::State,
    pre: &Result<C::Prepared, ControlError>,
    hold: &Option<C::Hold>,
    d: &mut C::State,
) -> (Command<T>, Result<C::Diag, ControlError>) {
    *d = *x;
    let (p, h) = match (pre, hold) {
        (Ok(p), Some(h)) => (p, h),
        (Err(e), _) => return (Command::zero(), Err(*e)),
        // A hold is missing only where the input failed (never with this pair).
        (Ok(_), None) => return (Command::zero(), Err(missing_hold())),
    };
    match law.eval_prepared(x, p, h) {
        Ok(e) => {
            *d = e.derivative;
            (e.command, Ok(e.diag))
        }
        Err(e) => (Command::zero(), Err(e)),
    }
}

/// One lane's sampled tick: command, and the diagnostics or the error; the next state in `next`.
#[inline(never)]
fn tick_lane<T: crate::Real, C: Controller<T>>(
    law: &C,
    x: &C::State,
    pre: &Result<C::Prepared, ControlError>,
    hold: &Option<C::Hold>,
    h: T,
    next: &mut C::State,
) -> (Command<T>, Result<C::Diag, ControlError>) {
    *next = *x;
    let (p, hl) = match (pre, hold) {
        (Ok(p), Some(hl)) => (p, hl),
        (Err(e), _) => return (Command::zero(), Err(*e)),
        (Ok(_), None) => return (Command::zero(), Err(missing_hold())),
    };
    match law.held_tick(x, p, hl, h) {
        Ok(t) => {
            *next = t.next;
            (t.command, Ok(t.diag))
        }
        Err(e) => (Command::zero(), Err(e)),
    }
}

/// The error of a lane past the lane scalar's width (never read).
const UNUSED: ControlError = ControlError::NonFinite {
    term: crate::Term::State,
};

// The lane loops index the lanes' arrays in lock step.
#[allow(clippy::needless_range_loop)]
impl<S: Lane, C> LaneLaw<S> for PerLaneLaw<C>
where
    C: Controller<S::Element> + Copy,
    C::State: OdeState<S::Element>,
{
    type Input = Lanes<C::Input>;
    type State = Lanes<C::State>;
    type Hold = Lanes<Option<C::Hold>>;
    type Diag = Lanes<Result<C::Diag, ControlError>>;
    type Prepared = Lanes<Result<C::Prepared, ControlError>>;

    fn prepare(&self, input: &Self::Input) -> (Self::Prepared, Mask<S>) {
        let mut pre = Lanes([Err(UNUSED); MAX_LANES]);
        for l in 0..S::LANES {
            pre.0[l] = prepare_lane(&self.laws[l], &input.0[l]);
        }
        let ok = gather::<S>(|l| if pre.0[l].is_ok() { c(1.0) } else { c(0.0) });
        (pre, ok.simd_gt(S::zero()))
    }

    fn prepare_error(&self, pre: &Self::Prepared, l: usize) -> Option<ControlError> {
        pre.0[l].err()
    }

    fn hold(&self, x: &Self::State, pre: &Self::Prepared) -> Self::Hold {
        let mut h = Lanes([None; MAX_LANES]);
        for l in 0..S::LANES {
            h.0[l] = hold_lane(&self.laws[l], &x.0[l], &pre.0[l]);
        }
        h
    }

    fn stage(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        d: &mut Self::State,
    ) -> LaneStage<S, Self::Diag> {
        let mut cmd = [Command::zero(); MAX_LANES];
        let mut diag = Lanes([Err(UNUSED); MAX_LANES]);
        for l in 0..S::LANES {
            (cmd[l], diag.0[l]) =
                eval_lane(&self.laws[l], &x.0[l], &pre.0[l], &hold.0[l], &mut d.0[l]);
        }
        stage_of(&cmd, diag)
    }

    fn stage_error(&self, st: &LaneStage<S, Self::Diag>, l: usize) -> Option<ControlError> {
        match st.diag.0[l] {
            Err(e) => Some(e),
            Ok(_) => st.lane_error(l),
        }
    }

    /// Each lane's own sampled tick ([`Controller::held_tick`]: the position loop holds the
    /// tick-start attitude target and runs its attitude law's tick).
    #[allow(clippy::too_many_arguments)]
    fn held_tick(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        h: S,
        _d: &mut Self::State,
        _xs: &mut Self::State,
        next: &mut Self::State,
        mut seen: impl FnMut(&LaneStage<S, Self::Diag>),
    ) -> LaneStage<S, Self::Diag> {
        let mut cmd = [Command::zero(); MAX_LANES];
        let mut diag = Lanes([Err(UNUSED); MAX_LANES]);
        for l in 0..S::LANES {
            (cmd[l], diag.0[l]) = tick_lane(
                &self.laws[l],
                &x.0[l],
                &pre.0[l],
                &hold.0[l],
                lane(h, l),
                &mut next.0[l],
            );
        }
        let st = stage_of(&cmd, diag);
        seen(&st);
        st
    }
}

/// A held term missing for a lane whose input passed: [`LaneLaw::hold`] gives every such lane
/// its held terms, so only a prepared input and hold of different steps reach this; reported as
/// the law's state, never a panic.
#[cold]
fn missing_hold() -> ControlError {
    ControlError::NonFinite {
        term: crate::Term::State,
    }
}
