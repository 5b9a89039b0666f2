//! The position loop around an attitude law ([`PositionLoop`]), written once over the lane
//! scalar: [`PositionKernel`] is its [`LaneLaw`] (the position filters (70), the force of (79)
//! per axis, the flat map and the attitude law's own kernel), which the scalar controller runs
//! at width 1 and a lock-step batch at `F64x4`/`F32x8`. Its checks, in order: the measured
//! position and the reference finite (prepared); at each evaluation the loop's state finite,
//! the flat map's guards, the attitude law's input guards, then its evaluation's checks.

use nalgebra::Vector3;

use super::{
    AttitudeKernel, FlatGuards, FlatMap, FlatSample, OfbPositionParams, OfbPositionState,
    PositionEval, attitude_from_force, thrust_axis,
};
use crate::batch::MAX_LANES;
use crate::controller::{Command, LaneLaw, LaneStage, LaneState, PerLane};
use crate::error::{ControlError, Term};
use crate::ode::{OdeState, rk4_step};
use crate::scalar::{Lane, Mask, Real, all, c, finite, lane, mask_lane, to_f64};
use core::convert::Infallible;

use super::AttitudeTarget;
#[cfg(doc)]
use super::PositionLoop;

/// The input of a [`PositionLoop`]: the measured position (no velocity), what the attitude law
/// senses, and the flat reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionInput<T, M> {
    /// Measured position `p` (m, inertial).
    pub p_m: Vector3<T>,
    /// What the attitude law measures (for the paper's law: `q` and `z` only).
    pub sensed: M,
    /// The flat reference at this instant.
    pub reference: FlatSample<T>,
}

impl<T: Real, M: crate::measurement::Sensed<T>> PositionInput<T, M> {
    /// The input from the canonical measurement: the position and what the attitude law senses
    /// (for the paper's law `q` and `z` only: no velocity).
    #[inline(always)]
    pub fn new(m: &crate::measurement::Measurement<T>, reference: FlatSample<T>) -> Self {
        PositionInput {
            p_m: m.p_m,
            sensed: M::sensed(m),
            reference,
        }
    }
}

/// The prepared input of a [`PositionKernel`]: the input, the position error and what the
/// input guards read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionPrepared<T, M> {
    /// The input.
    pub input: PositionInput<T, M>,
    /// `e = p_d − p` (m).
    pub e_m: Vector3<T>,
    /// The sums of the measured position's and of the reference's components.
    pub sums: (T, T),
}

/// State of a [`PositionLoop`]: the position loop's and the attitude law's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionLoopState<T, A> {
    /// The position loop's filters.
    pub position: OfbPositionState<T>,
    /// The attitude law's state.
    pub attitude: A,
}

impl<T: Lane, A: OdeState<T>> OdeState<T> for PositionLoopState<T, A> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            position: self.position.add_scaled(k, &d.position),
            attitude: self.attitude.add_scaled(k, &d.attitude),
        }
    }
}

impl<S: Lane, A: PerLane<S>> PerLane<S> for PositionLoopState<S, A> {
    type Scalar = PositionLoopState<S::Element, A::Scalar>;
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        PositionLoopState {
            position: self.position.lane(l),
            attitude: self.attitude.lane(l),
        }
    }
}

impl<S: Lane, A: LaneState<S>> LaneState<S> for PositionLoopState<S, A> {
    #[inline(always)]
    fn select(&self, m: Mask<S>, o: &Self) -> Self {
        PositionLoopState {
            position: self.position.select(m, &o.position),
            attitude: self.attitude.select(m, &o.attitude),
        }
    }
    fn splat(x: &Self::Scalar) -> Self {
        PositionLoopState {
            position: OfbPositionState::splat(&x.position),
            attitude: A::splat(&x.attitude),
        }
    }
}

/// What one evaluation of the loop computes before its attitude law's: the position
/// evaluation, the flat map of its force and the attitude law's prepared input for the target.
#[derive(Clone, Copy, Debug)]
pub struct LoopTarget<T, P> {
    /// The position evaluation.
    pub position: PositionEval<T>,
    /// The flat map (the attitude target and what its guards read).
    pub map: FlatMap<T>,
    /// The attitude law's input-only terms for the target.
    pub attitude_pre: P,
    /// The sum of the loop's filter states (finite exactly when they are).
    pub state_sum: T,
    /// `b3·e3` of the measured attitude, `cos θ cos φ` (the loop's body tilt guard reads it).
    pub cos_body_tilt: T,
    /// Per lane 0 where every check of the target passes (the loop's state, the flat map's
    /// guards, the body tilt, the attitude law's input guards), NaN elsewhere.
    pub poison: T,
}

/// What a [`PositionLoop`] step's start computes: the loop's evaluation and the attitude law's
/// held terms for its target (the step holds both).
#[derive(Clone, Copy, Debug)]
pub struct StepStart<T, H, P> {
    /// The loop's evaluation at the start.
    pub target: LoopTarget<T, P>,
    /// The attitude law's held terms.
    pub attitude_hold: H,
}

/// Held terms of a [`PositionLoop`]: the position signs, and what the step's start computed
/// (a lane whose start failed a guard is stopped by the start's evaluation, which names it).
#[derive(Clone, Copy, Debug)]
pub struct PositionLoopHold<T, H, P> {
    /// `sgn(e + e_f)` per axis.
    pub position: Vector3<T>,
    /// The step's start.
    pub start: StepStart<T, H, P>,
}

impl<S: Lane, H: PerLane<S>, P: Copy> PerLane<S> for PositionLoopHold<S, H, P> {
    /// The position signs and the attitude law's held terms.
    type Scalar = (Vector3<S::Element>, H::Scalar);
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        (
            self.position.map(|x| lane(x, l)),
            self.start.attitude_hold.lane(l),
        )
    }
}

/// Diagnostics of a [`PositionLoop`] evaluation.
#[derive(Clone, Copy, Debug)]
pub struct PositionLoopDiag<T, D> {
    /// The attitude target handed to the attitude law.
    pub target: AttitudeTarget<T>,
    /// The force of the thrust (N, inertial).
    pub force_n: Vector3<T>,
    /// `e = p_d − p` (m).
    pub e_m: Vector3<T>,
    /// The attitude law's diagnostics.
    pub attitude: D,
}

/// Diagnostics of a [`PositionKernel`] evaluation: the loop's ([`PositionLoopDiag`], what a
/// lane reads out) and what its checks need — each lane's first failed check before the
/// attitude law's evaluation, and that evaluation's command and state sum.
#[derive(Clone, Copy, Debug)]
pub struct PositionLaneDiag<T, D> {
    /// The loop's diagnostics.
    pub diag: PositionLoopDiag<T, D>,
    /// Per lane: the loop's state, the flat map's guards or the attitude law's input guards
    /// failed (lanes past the lane scalar's width are `None`).
    pub errors: [Option<ControlError>; MAX_LANES],
    /// The attitude law's command (its thrust is replaced by the loop's).
    pub attitude_command: Command<T>,
    /// The attitude law's state sum.
    pub attitude_state_sum: T,
}

impl<S: Lane, D: PerLane<S>> PerLane<S> for PositionLaneDiag<S, D> {
    type Scalar = PositionLoopDiag<S::Element, D::Scalar>;
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        let d = &self.diag;
        PositionLoopDiag {
            target: d.target.map(|x| lane(x, l)),
            force_n: d.force_n.map(|x| lane(x, l)),
            e_m: d.e_m.map(|x| lane(x, l)),
            attitude: d.attitude.lane(l),
        }
    }
}

/// The position loop's lane kernel: the loop's gains, its flat map's guards and the attitude
/// law's kernel `K` (one lane per run; at width 1 the scalar [`PositionLoop`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionKernel<S, K> {
    /// The loop's gains.
    pub position: OfbPositionParams<S>,
    /// The flat map's guards.
    pub guards: FlatGuards<S>,
    /// Smallest `b3·e3` of the measured attitude ([`OfbPositionParams::cos_body_tilt_min`]).
    pub cos_body_tilt_min: S,
    /// The attitude law's kernel, without its own thrust's tilt guard
    /// ([`AttitudeLaw::without_thrust_guard`](super::AttitudeLaw::without_thrust_guard)).
    pub attitude: K,
}

impl<S: Lane, K: AttitudeKernel<S>> PositionKernel<S, K> {
    /// The loop's evaluation at filter state `x` and position signs `signs` up to the attitude
    /// law's input (with its checks: [`LoopTarget::poison`]).
    #[inline(always)]
    pub fn target(
        &self,
        x: &OfbPositionState<S>,
        pre: &PositionPrepared<S, K::Sensed>,
        signs: &Vector3<S>,
    ) -> LoopTarget<S, K::Prepared> {
        let r = &pre.input.reference;
        let position = self.position.force(x, &pre.e_m, r, signs);
        let q = K::attitude(&pre.input.sensed);
        let map = attitude_from_force(
            &position.jet,
            [r.yaw_rad, r.yaw_rate_rad_s, r.yaw_acc_rad_s2],
            &q,
        );
        let a_in = K::input(&pre.input.sensed, &map.target);
        let (attitude_pre, a_ok) = self.attitude.prepare(&a_in);
        let state_sum = x.finiteness_sum();
        let cos_body_tilt = q.tilt_factor();
        let ok = finite(state_sum)
            & map.ok(&self.guards)
            & cos_body_tilt.simd_ge(self.cos_body_tilt_min)
            & a_ok;
        LoopTarget {
            position,
            map,
            attitude_pre,
            state_sum,
            cos_body_tilt,
            poison: S::zero().select(ok, c(f64::NAN)),
        }
    }

    /// The first failed check of lane `l` of `t` before the attitude law's input guards: the
    /// loop's state, the flat map's guards, then the measured tilt.
    pub fn map_error(&self, t: &LoopTarget<S, K::Prepared>, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        if !lane(t.state_sum, l).is_finite() {
            return Some(ControlError::NonFinite { term: Term::State });
        }
        if let Some(e) = t.map.lane_error(&self.guards, l) {
            return Some(e);
        }
        let (ct, ctmin) = (lane(t.cos_body_tilt, l), lane(self.cos_body_tilt_min, l));
        // NaN fails the guard, as in the mask.
        if ct.partial_cmp(&ctmin).is_none_or(|o| o.is_lt()) {
            let deg = |x: S::Element| to_f64(x).clamp(-1.0, 1.0).acos().to_degrees();
            return Some(ControlError::BodyTilt {
                tilt_deg: deg(ct),
                guard_deg: deg(ctmin),
                desired_deg: deg(lane(t.map.cos_tilt, l)),
            });
        }
        None
    }

    /// Each lane's first failed check of `t`.
    #[inline(always)]
    fn errors(&self, t: &LoopTarget<S, K::Prepared>) -> [Option<ControlError>; MAX_LANES] {
        let mut e = [None; MAX_LANES];
        let ok = finite(t.poison);
        if !all(ok) {
            self.fill_errors(t, ok, &mut e);
        }
        e
    }

    #[cold]
    #[inline(never)]
    fn fill_errors(
        &self,
        t: &LoopTarget<S, K::Prepared>,
        ok: Mask<S>,
        e: &mut [Option<ControlError>; MAX_LANES],
    ) {
        for (l, slot) in e.iter_mut().enumerate().take(S::LANES) {
            if !mask_lane(ok, l) {
                *slot = self
                    .map_error(t, l)
                    .or_else(|| self.attitude.prepare_error(&t.attitude_pre, l));
            }
        }
    }

    /// The loop's evaluation from its target `t` (with its `errors`, and `thrust`, its
    /// [`thrust`](Self::thrust)) and the attitude law's evaluation `a` of it: that thrust, the
    /// attitude law's torque.
    /// The thrust of the target `t`: `F·b3`, along the measured body z axis.
    #[inline(always)]
    fn thrust(&self, t: &LoopTarget<S, K::Prepared>, sensed: &K::Sensed) -> S {
        t.position.force_n.dot(&thrust_axis(&K::attitude(sensed)))
    }

    #[inline(always)]
    fn stage_of(
        &self,
        t: &LoopTarget<S, K::Prepared>,
        errors: &[Option<ControlError>; MAX_LANES],
        thrust: S,
        a: &LaneStage<S, K::Diag>,
    ) -> LaneStage<S, PositionLaneDiag<S, K::Diag>> {
        let a_thrust = a.command.thrust_n;
        // Every check of the loop's evaluation in its state sum (NaN where one fails): the
        // loop's state and target, the attitude law's state and thrust (its torque is the
        // loop's, which `LaneStage::ok` tests).
        #[allow(clippy::eq_op)] // `x − x`: 0 for a finite x, NaN otherwise
        let sum = t.state_sum + a.state_sum + (a_thrust - a_thrust) + t.poison;
        LaneStage {
            command: Command {
                thrust_n: thrust,
                torque_nm: a.command.torque_nm,
            },
            diag: PositionLaneDiag {
                diag: PositionLoopDiag {
                    target: t.map.target,
                    force_n: t.position.force_n,
                    e_m: t.position.e_m,
                    attitude: a.diag,
                },
                errors: *errors,
                attitude_command: a.command,
                attitude_state_sum: a.state_sum,
            },
            state_sum: sum,
        }
    }
}

impl<S: Lane, K: AttitudeKernel<S>> LaneLaw<S> for PositionKernel<S, K>
where
    K::Hold: PerLane<S>,
{
    type Input = PositionInput<S, K::Sensed>;
    type State = PositionLoopState<S, K::State>;
    type Hold = PositionLoopHold<S, K::Hold, K::Prepared>;
    type Diag = PositionLaneDiag<S, K::Diag>;
    type Prepared = PositionPrepared<S, K::Sensed>;

    #[inline(always)]
    fn prepare(&self, input: &Self::Input) -> (Self::Prepared, Mask<S>) {
        let sums = (input.p_m.sum(), input.reference.finiteness_sum());
        let pre = PositionPrepared {
            input: *input,
            e_m: input.reference.p_m - input.p_m,
            sums,
        };
        (pre, finite(sums.0) & finite(sums.1))
    }

    fn prepare_error(&self, pre: &Self::Prepared, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        let term = if !lane(pre.sums.0, l).is_finite() {
            Term::Measurement
        } else if !lane(pre.sums.1, l).is_finite() {
            Term::Reference
        } else {
            return None;
        };
        Some(ControlError::NonFinite { term })
    }

    /// The position signs, and the step's start: the target at `x` and the attitude law's held
    /// terms for it.
    #[inline(always)]
    fn hold(&self, x: &Self::State, pre: &Self::Prepared) -> Self::Hold {
        let position = self.position.hold(&x.position, &pre.e_m);
        let target = self.target(&x.position, pre, &position);
        PositionLoopHold {
            position,
            start: StepStart {
                attitude_hold: self.attitude.hold(&x.attitude, &target.attitude_pre),
                target,
            },
        }
    }

    /// One evaluation at `x` (the continuous loop): the target at `x`, the attitude law's
    /// evaluation on it with the step's held terms.
    #[inline(always)]
    fn stage(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        d: &mut Self::State,
    ) -> LaneStage<S, Self::Diag> {
        let t = self.target(&x.position, pre, &hold.position);
        let errors = self.errors(&t);
        let a = self.attitude.stage(
            &x.attitude,
            &t.attitude_pre,
            &hold.start.attitude_hold,
            &mut d.attitude,
        );
        d.position = t.position.derivative;
        let thrust = self.thrust(&t, &pre.input.sensed);
        self.stage_of(&t, &errors, thrust, &a)
    }

    fn stage_error(&self, st: &LaneStage<S, Self::Diag>, l: usize) -> Option<ControlError> {
        let d = &st.diag;
        if let Some(e) = d.errors[l] {
            return Some(e);
        }
        let a = LaneStage {
            command: d.attitude_command,
            diag: d.diag.attitude,
            state_sum: d.attitude_state_sum,
        };
        if !mask_lane(a.ok(), l)
            && let Some(e) = self.attitude.stage_error(&a, l)
        {
            return Some(e);
        }
        // The loop's own thrust is `u = F·b3`, not the attitude law's of (67).
        match (LaneStage {
            command: st.command,
            diag: (),
            state_sum: S::zero(),
        })
        .lane_error(l)
        {
            Some(ControlError::NonFinite { term: Term::Thrust }) => Some(ControlError::NonFinite {
                term: Term::ForceThrust,
            }),
            e => e,
        }
    }

    /// A sampled tick: the attitude target of the tick's start is held over the tick, as every
    /// law's input is in a sampled tick, so the attitude law runs its own tick (the paper's law:
    /// its NN weights in closed form) on it; the position loop's filters advance by RK4 with the
    /// measurement held. The flat map and the attitude law's input terms are computed once.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn held_tick(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        h: S,
        d: &mut Self::State,
        xs: &mut Self::State,
        next: &mut Self::State,
        mut seen: impl FnMut(&LaneStage<S, Self::Diag>),
    ) -> LaneStage<S, Self::Diag> {
        let t = &hold.start.target;
        let errors = self.errors(t);
        // The tick's five evaluations share the start's target and the held measurement.
        let thrust = self.thrust(t, &pre.input.sensed);
        let a1 = self.attitude.held_tick(
            &x.attitude,
            &t.attitude_pre,
            &hold.start.attitude_hold,
            h,
            &mut d.attitude,
            &mut xs.attitude,
            &mut next.attitude,
            #[inline(always)]
            |a| seen(&self.stage_of(t, &errors, thrust, a)),
        );
        let r = &pre.input.reference;
        let Ok(position) = rk4_step(
            &x.position,
            h,
            Some(t.position.derivative),
            #[inline(always)]
            |_, xs: &OfbPositionState<S>| {
                Ok::<_, Infallible>(
                    self.position
                        .force(xs, &pre.e_m, r, &hold.position)
                        .derivative,
                )
            },
        );
        next.position = position;
        self.stage_of(t, &errors, thrust, &a1)
    }
}
