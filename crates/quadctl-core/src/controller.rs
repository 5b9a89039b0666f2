//! The shape every control law in quadctl takes.
//!
//! A controller is a continuous-time system `ẋ_c = f(x_c, y, h)`, `(u, τ) = g(x_c, y, h)` in its
//! own state `x_c`, driven by what it measures `y` (its [`Controller::Input`]: an output-feedback
//! law gets a type with no velocity fields) and by a *hold* `h` of its discontinuous terms
//! (`sgn(·)` of (39), (79)), evaluated once per integration step and held over its stages
//! (errata, "How to integrate"). This split lets the same law run
//!
//! * inside the simulator's joint RK4 (continuous mode: the runner owns `x_c` as part of the
//!   closed-loop state), or
//! * as a discrete-time system on a flight computer through [`Sampled`], which reads a held
//!   measurement, emits a command (zero-order hold) and advances `x_c` over the period with RK4.
//!
//! Each of quadctl's laws is written once, as a lane kernel ([`LaneLaw`], over the lane scalar
//! `S`); its validated law type is a [`KernelLaw`], whose [`Controller`] is that kernel at width
//! 1 (a blanket impl). A user's scalar law may implement [`Controller`] directly.

use nalgebra::Vector3;

use crate::error::{AttitudeSingularity, ControlError, Term};
use crate::ode::{OdeState, rk4_step, rk4_step_in_place};
use crate::scalar::{Lane, Mask, Real, finite, lane};
use core::convert::Infallible;

crate::fields::lane_struct! {
    signal;
    /// Collective thrust along body z (N) and body torque (N·m): the input of (1).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Command<T> {
        /// Collective thrust `u` along body z (N), positive up in the body frame.
        pub thrust_n: T,
        /// Body torque `τ` (N·m), body frame.
        pub torque_nm: Vector3<T>,
    }
}

impl<T: Real> Command<T> {
    /// No thrust, no torque.
    pub fn zero() -> Self {
        Self {
            thrust_n: T::zero(),
            torque_nm: Vector3::zeros(),
        }
    }
}

/// One evaluation of a controller: its command, the derivative of its state and diagnostics.
#[derive(Clone, Copy, Debug)]
pub struct Eval<T, S, D> {
    /// The command at this evaluation.
    pub command: Command<T>,
    /// `ẋ_c`, the derivative of the controller state.
    pub derivative: S,
    /// Intermediate signals of this evaluation.
    pub diag: D,
}

/// The guards a runner applies between steps on behalf of a law: conditions one evaluation cannot
/// see, declared by the law whose math needs them (a smooth law is not stopped by another law's
/// singularity).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunnerGuards {
    /// Stop the run when `e0` of (8) changes sign between two steps, citing the law's term that
    /// is singular at e0 = 0. The law's own `|e0|` guard checks each evaluation; this catches
    /// a step that jumps over its band. `None`: the law is defined and continuous through an
    /// attitude error of 180° (PD, SO(3)).
    pub e0_sign_flip: Option<AttitudeSingularity>,
}

/// A control law as a continuous-time system with held discontinuities (see the module docs).
pub trait Controller<T: Real> {
    /// What the law measures. Output-feedback laws take a type without velocity fields.
    type Input: Copy;
    /// The law's own dynamic state (filters, adaptive weights).
    type State: OdeState<T>;
    /// Discontinuous terms evaluated once per step and held over its stages.
    type Hold: Copy;
    /// Diagnostics of one evaluation (intermediate signals for logs and figures).
    type Diag: Copy;
    /// The terms of an evaluation that depend on the input alone. [`Sampled`] computes them once
    /// per tick, since its input is held over the four RK4 stages.
    type Prepared: Copy;

    /// The runner-level guards this law's math needs (default: none).
    fn runner_guards(&self) -> RunnerGuards {
        RunnerGuards::default()
    }

    /// The state at t = 0, from the first measurement (e.g. `p(0)` of (29), `ξ2(0) = e_v(0)`).
    fn initial_state(&self, input: &Self::Input) -> Result<Self::State, ControlError>;

    /// Evaluates the held terms at the start of a step.
    fn hold(&self, state: &Self::State, prepared: &Self::Prepared) -> Self::Hold;

    /// The input-only terms of an evaluation (with the input's guards).
    fn prepare(&self, input: &Self::Input) -> Result<Self::Prepared, ControlError>;

    /// Command, state derivative and diagnostics from prepared input terms.
    fn eval_prepared(
        &self,
        state: &Self::State,
        prepared: &Self::Prepared,
        hold: &Self::Hold,
    ) -> Result<Eval<T, Self::State, Self::Diag>, ControlError>;

    /// One sampled tick with the input held ([`Sampled::step`]): the command and diagnostics of
    /// the evaluation at `x`, and the state after one classical RK4 step of period `h`; the
    /// first failed evaluation is the error. Default: [`held_tick_rk4`]. A [`KernelLaw`] returns
    /// [`held_tick_scalar`] (its blanket impl), so a scalar run and a lane of a lock-step batch
    /// compute the same bits.
    #[inline]
    fn held_tick(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        h: T,
    ) -> Result<HeldTick<T, Self::Diag, Self::State>, ControlError> {
        held_tick_rk4(self, x, pre, hold, h)
    }

    /// Command, state derivative and diagnostics at one stage.
    #[inline]
    fn eval(
        &self,
        state: &Self::State,
        input: &Self::Input,
        hold: &Self::Hold,
    ) -> Result<Eval<T, Self::State, Self::Diag>, ControlError> {
        self.eval_prepared(state, &self.prepare(input)?, hold)
    }
}

pub use crate::lane_values::{LaneState, PerLane, gather_state};

/// A control law written once over the lane scalar `S` ([`Lane`]): the kernel that the scalar
/// [`Controller`] runs at width 1 ([`prepare_scalar`], [`eval_scalar`]) and the lock-step
/// [`crate::batch::tick_lanes`] runs at `F64x4`/`F32x8`. Guards are masks: [`prepare`] and
/// [`stage`] say which lanes pass, and [`prepare_error`] / [`LaneStage::lane_error`] name the
/// first failed check of one lane, in the order the law states its checks.
///
/// [`prepare`]: LaneLaw::prepare
/// [`stage`]: LaneLaw::stage
/// [`prepare_error`]: LaneLaw::prepare_error
pub trait LaneLaw<S: Lane> {
    /// What the law measures (per lane).
    type Input: Copy;
    /// The law's own state (per lane).
    type State: LaneState<S>;
    /// Discontinuous terms held over a step (per lane).
    type Hold: PerLane<S>;
    /// Diagnostics of one evaluation (per lane).
    type Diag: PerLane<S>;
    /// The input-only terms of an evaluation.
    type Prepared: Copy;

    /// The input-only terms, and the lanes whose input guards pass.
    fn prepare(&self, input: &Self::Input) -> (Self::Prepared, Mask<S>);
    /// The first failed input guard of lane `l` (`None` when its guards pass).
    fn prepare_error(&self, pre: &Self::Prepared, l: usize) -> Option<ControlError>;
    /// The first failed check of lane `l` of the evaluation `st` (called for the lanes
    /// [`LaneStage::ok`] fails). Default: [`LaneStage::lane_error`]; a law whose evaluation has
    /// guards of its own (a flat map's tilt limit) names them here.
    #[inline(always)]
    fn stage_error(&self, st: &LaneStage<S, Self::Diag>, l: usize) -> Option<ControlError> {
        st.lane_error(l)
    }
    /// The held terms at the start of a step.
    fn hold(&self, x: &Self::State, pre: &Self::Prepared) -> Self::Hold;
    /// One evaluation at state `x`; the state derivative is written to `d` (every component).
    fn stage(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        d: &mut Self::State,
    ) -> LaneStage<S, Self::Diag>;

    /// A sampled tick's evaluations with the input held ([`Sampled::step`]): the evaluation at
    /// `x` (returned), then one classical RK4 step of the state over `h` into `next` (every
    /// component written; neither `next`'s nor the scratch buffers' `d`, `xs` content on entry
    /// is read), each evaluation (stages 1 to 4, in order) shown to `seen`. The default is
    /// [`stage`](LaneLaw::stage) under [`rk4_step_in_place`]; a law may compute the same step in
    /// fewer operations (the paper's law: its NN weights in the tick's closed form).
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
        let e1 = self.stage(x, pre, hold, d);
        seen(&e1);
        let Ok(()) = rk4_step_in_place(
            x,
            h,
            d,
            xs,
            next,
            #[inline(always)]
            |_, xs, d| {
                seen(&self.stage(xs, pre, hold, d));
                Ok::<(), Infallible>(())
            },
        );
        e1
    }
}

/// One evaluation of a [`LaneLaw`]: command, diagnostics and what its checks test.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneStage<S, D> {
    /// The command at this evaluation.
    pub command: Command<S>,
    /// Intermediate signals of this evaluation.
    pub diag: D,
    /// The sum of the components of the state the stage was evaluated at (finite exactly when
    /// they all are, short of overflow; zero for a stateless law).
    pub state_sum: S,
}

impl<S: Lane, D> LaneStage<S, D> {
    /// Per lane: every check of the stage passes (state, torque and thrust finite). A lane
    /// whose finite terms sum past the largest float is reported failed here and cleared by
    /// [`lane_error`](Self::lane_error), which tests each term.
    #[inline(always)]
    pub fn ok(&self) -> Mask<S> {
        let t = &self.command.torque_nm;
        finite(self.state_sum + t.x + t.y + t.z + self.command.thrust_n)
    }

    /// The first failed check of lane `l`, in order: state, torque τ, thrust u.
    pub fn lane_error(&self, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        let term = if !lane(self.state_sum, l).is_finite() {
            Term::State
        } else if !self
            .command
            .torque_nm
            .iter()
            .all(|v| lane(*v, l).is_finite())
        {
            Term::Torque
        } else if !lane(self.command.thrust_n, l).is_finite() {
            Term::Thrust
        } else {
            return None;
        };
        Some(ControlError::NonFinite { term })
    }
}

/// A validated law whose evaluation is its lane kernel ([`LaneLaw`]) at width 1. Its scalar
/// [`Controller`] comes from the blanket impl below, so a scalar run, a lane of a lock-step
/// batch, the MCU and the C API compute the same bits; the law adds only what a kernel cannot
/// know: its state at t = 0 and the runner's guards.
///
/// ```
/// use quadctl_core::controller::{KernelLaw, eval_scalar, prepare_scalar};
/// use quadctl_core::nalgebra::{SMatrix, Vector3};
/// use quadctl_core::ofb::{OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params};
/// use quadctl_core::{Controller, Quat};
///
/// let law = Xian2015Ofb::new(Xian2015Params::<f64>::paper(SMatrix::zeros())).expect("valid");
/// let input = OfbInput {
///     meas: OutputMeasurement { q: Quat::from_axis_angle(&Vector3::x(), 0.1), z_m: 0.6 },
///     reference: TrackingReference {
///         q_d: Quat::identity(),
///         omega_d_rad_s: Vector3::zeros(),
///         omega_d_dot_rad_s2: Vector3::zeros(),
///         z_d_m: 1.0,
///     },
/// };
/// let x = law.initial_state(&input).expect("inside the law's domain");
/// let pre = law.prepare(&input).expect("a finite input");
/// let hold = law.hold(&x, &pre);
/// // The scalar controller is the kernel at width 1: the same command, bit for bit.
/// let kernel = prepare_scalar(law.kernel(), &input).expect("the same guards");
/// assert_eq!(
///     law.eval_prepared(&x, &pre, &hold).expect("finite").command,
///     eval_scalar(law.kernel(), &x, &kernel, &hold).expect("finite").command,
/// );
/// ```
pub trait KernelLaw<T: Real> {
    /// The law's lane kernel (its validated parameters).
    type Kernel: LaneLaw<T>;
    /// The diagnostics the scalar controller reports ([`KernelLaw::diag`] of the kernel's).
    type Diag: Copy;
    /// The kernel (width 1).
    fn kernel(&self) -> &Self::Kernel;
    /// The state at t = 0, from the first measurement (e.g. `p(0)` of (29), `ξ2(0) = e_v(0)`),
    /// with the input guards the law applies at its start.
    fn initial(&self, input: &KernelInput<T, Self>) -> Result<KernelState<T, Self>, ControlError>;
    /// The scalar diagnostics of one kernel evaluation.
    fn diag(d: &<Self::Kernel as LaneLaw<T>>::Diag) -> Self::Diag;
    /// The runner-level guards this law's math needs (default: none).
    fn declared_guards(&self) -> RunnerGuards {
        RunnerGuards::default()
    }
}

/// The input of a [`KernelLaw`]'s kernel.
pub type KernelInput<T, L> = <<L as KernelLaw<T>>::Kernel as LaneLaw<T>>::Input;
/// The state of a [`KernelLaw`]'s kernel.
pub type KernelState<T, L> = <<L as KernelLaw<T>>::Kernel as LaneLaw<T>>::State;

/// The scalar controller of every [`KernelLaw`]: its kernel at width 1 ([`prepare_scalar`],
/// [`eval_scalar`], [`held_tick_scalar`]).
impl<T: Real, L: KernelLaw<T> + ?Sized> Controller<T> for L {
    type Input = KernelInput<T, L>;
    type State = KernelState<T, L>;
    type Hold = <L::Kernel as LaneLaw<T>>::Hold;
    type Diag = L::Diag;
    type Prepared = <L::Kernel as LaneLaw<T>>::Prepared;

    fn runner_guards(&self) -> RunnerGuards {
        KernelLaw::declared_guards(self)
    }

    fn initial_state(&self, input: &Self::Input) -> Result<Self::State, ControlError> {
        KernelLaw::initial(self, input)
    }

    #[inline]
    fn hold(&self, x: &Self::State, pre: &Self::Prepared) -> Self::Hold {
        self.kernel().hold(x, pre)
    }

    #[inline]
    fn prepare(&self, input: &Self::Input) -> Result<Self::Prepared, ControlError> {
        prepare_scalar(self.kernel(), input)
    }

    #[inline]
    fn eval_prepared(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
    ) -> Result<Eval<T, Self::State, Self::Diag>, ControlError> {
        let e = eval_scalar(self.kernel(), x, pre, hold)?;
        Ok(Eval {
            command: e.command,
            derivative: e.derivative,
            diag: L::diag(&e.diag),
        })
    }

    #[inline]
    fn held_tick(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        h: T,
    ) -> Result<HeldTick<T, Self::Diag, Self::State>, ControlError> {
        let t = held_tick_scalar(self.kernel(), x, pre, hold, h)?;
        Ok(HeldTick {
            command: t.command,
            diag: L::diag(&t.diag),
            next: t.next,
        })
    }
}

/// [`Controller::prepare`] of a width-1 [`LaneLaw`]: the prepared terms, or the first failed
/// input guard.
#[inline(always)]
pub fn prepare_scalar<T: Real, L: LaneLaw<T>>(
    law: &L,
    input: &L::Input,
) -> Result<L::Prepared, ControlError> {
    let (pre, ok) = law.prepare(input);
    match ok {
        true => Ok(pre),
        // A failed input guard names itself (each law's tests check it); were one not to, the
        // input is still refused, as a non-finite measurement, rather than a panic: no panic
        // path is reachable from a tick (docs/embedding.md, checked on the MCU build).
        false => Err(law
            .prepare_error(&pre, 0)
            .unwrap_or(ControlError::NonFinite {
                term: Term::Measurement,
            })),
    }
}

/// [`Controller::eval_prepared`] of a width-1 [`LaneLaw`].
#[inline(always)]
pub fn eval_scalar<T: Real, L: LaneLaw<T>>(
    law: &L,
    x: &L::State,
    pre: &L::Prepared,
    hold: &L::Hold,
) -> Result<Eval<T, L::State, L::Diag>, ControlError> {
    let mut d = *x;
    let st = law.stage(x, pre, hold, &mut d);
    if !st.ok()
        && let Some(e) = law.stage_error(&st, 0)
    {
        return Err(e);
    }
    Ok(Eval {
        command: st.command,
        derivative: d,
        diag: st.diag,
    })
}

/// [`Controller::held_tick`] of a width-1 [`LaneLaw`] ([`LaneLaw::held_tick`]): the first
/// failed check of the four evaluations is the error.
#[inline(always)]
pub fn held_tick_scalar<T: Real, L: LaneLaw<T>>(
    law: &L,
    x: &L::State,
    pre: &L::Prepared,
    hold: &L::Hold,
    h: T,
) -> Result<HeldTick<T, L::Diag, L::State>, ControlError> {
    let (mut d, mut xs, mut next) = (*x, *x, *x);
    let mut err = None;
    let e1 = law.held_tick(x, pre, hold, h, &mut d, &mut xs, &mut next, |st| {
        if err.is_none() && !st.ok() {
            err = law.stage_error(st, 0);
        }
    });
    match err {
        Some(e) => Err(e),
        None => Ok(HeldTick {
            command: e1.command,
            diag: e1.diag,
            next,
        }),
    }
}

/// [`Controller::held_tick`]'s default: [`Controller::eval_prepared`] under [`rk4_step`].
#[inline(always)]
pub fn held_tick_rk4<T: Real, C: Controller<T> + ?Sized>(
    ctl: &C,
    x: &C::State,
    pre: &C::Prepared,
    hold: &C::Hold,
    h: T,
) -> Result<HeldTick<T, C::Diag, C::State>, ControlError> {
    let e1 = ctl.eval_prepared(x, pre, hold)?;
    let next = rk4_step(
        x,
        h,
        Some(e1.derivative),
        #[inline(always)]
        |_, xs| ctl.eval_prepared(xs, pre, hold).map(|e| e.derivative),
    )?;
    Ok(HeldTick {
        command: e1.command,
        diag: e1.diag,
        next,
    })
}

/// A tick with the input held ([`Controller::held_tick`]): the command and diagnostics of its
/// first evaluation, and the state after it.
#[derive(Clone, Copy, Debug)]
pub struct HeldTick<T, D, X> {
    /// The command of the evaluation at the tick's start.
    pub command: Command<T>,
    /// Diagnostics of that evaluation.
    pub diag: D,
    /// The law's state after the tick.
    pub next: X,
}

/// The output of one [`Sampled`] tick.
#[derive(Clone, Copy, Debug)]
pub struct Tick<T, D, H> {
    /// The command to hold until the next tick (evaluated at the tick's start).
    pub command: Command<T>,
    /// Diagnostics of that evaluation.
    pub diag: D,
    /// The discontinuous terms held over the tick.
    pub hold: H,
}

/// A controller run as a discrete-time system at a fixed period: at each tick it evaluates the
/// command from its current state and the sampled input (output held until the next tick), then
/// advances its state over the period by one classical RK4 step with that input held. Fixed cost
/// per call (four evaluations), no allocation.
#[derive(Clone, Copy, Debug)]
pub struct Sampled<T: Real, C: Controller<T>> {
    /// The wrapped law (its parameters; the state is kept by the wrapper).
    pub controller: C,
    state: Option<C::State>,
}

impl<T: Real, C: Controller<T>> Sampled<T, C> {
    /// Wraps `controller`; the first [`step`](Self::step) initialises the state from its input.
    pub fn new(controller: C) -> Self {
        Self {
            controller,
            state: None,
        }
    }

    /// The controller state, once the first tick has initialised it.
    pub fn state(&self) -> Option<&C::State> {
        self.state.as_ref()
    }

    /// Forgets the state: the next tick re-initialises it from its input.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One tick of period `dt_s` (s). Returns the command to hold until the next tick, with the
    /// diagnostics and the held terms of the tick. On error the state is left as it was.
    pub fn step(
        &mut self,
        input: &C::Input,
        dt_s: T,
    ) -> Result<Tick<T, C::Diag, C::Hold>, ControlError> {
        let x = match self.state {
            Some(x) => x,
            None => self.controller.initial_state(input)?,
        };
        let ctl = &self.controller;
        // The input is held over the period: its terms are the same at every stage.
        let pre = ctl.prepare(input)?;
        let hold = ctl.hold(&x, &pre);
        let HeldTick {
            command,
            diag,
            next,
        } = ctl.held_tick(&x, &pre, &hold, dt_s)?;
        self.state = Some(next);
        Ok(Tick {
            command,
            diag,
            hold,
        })
    }
}
