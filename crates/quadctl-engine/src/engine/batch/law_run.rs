//! The law of a lock-step run behind `dyn` ([`LawRun`]): its lanes' state, the RK4's buffers
//! and its last evaluation, so that the loop is compiled once per lane type and instruction set,
//! not once per law. The loop calls it once per tick (sampled) or per stage (continuous), once
//! per evaluation for the lanes' outcomes, and per lane for what a view shows.

use super::law_call::{self, At, StageOut, Tick, TickBufs};
use super::*;
use crate::lane_law::ScalarState;
use crate::law::AnyState;
use quadctl_core::ode::rk4_weights;
use quadctl_core::{ControlError, RunnerGuards};

/// One lane's outcome of an evaluation, as the loop reads it ([`LawRun::outcomes`]).
#[derive(Clone, Copy)]
pub(super) struct LaneOutcome {
    /// The lane's first failed check.
    pub(super) error: Option<ControlError>,
    /// `e0` of (8) (the runner's sign-flip guard reads it).
    pub(super) e0: f64,
    /// The held terms as a view shows them (attitude axes 1–3, altitude).
    pub(super) hold: [f64; 4],
}

impl LaneOutcome {
    /// No evaluation (no error, `e0` = 1, nothing held).
    pub(super) const NONE: LaneOutcome = LaneOutcome {
        error: None,
        e0: 1.0,
        hold: [0.0; 4],
    };
}

/// A lane's first failed check in a step: the time of the stage and the error.
pub(super) type StageFail = Option<(f64, ControlError)>;

/// A lock-step run's law (see the module docs). `avx2`: in the loop's AVX2 copy (the law's
/// code built for AVX2, `law_call`).
pub(super) trait LawRun<S: Lane> {
    /// Before the first step, on the thread that flies the run.
    fn begin(&self);
    /// Run `l`'s runner-level guards (the law's declaration).
    fn runner_guards(&self, l: usize) -> RunnerGuards;
    /// Run `l`'s initial state by its own scalar law, pending until
    /// [`LawRun::commit_initial`] (a placeholder when its law rejects the input).
    fn initial(&mut self, l: usize, input: &LaneInput<'_, Elem<S>>) -> Result<(), ControlError>;
    /// The lanes' state: the pending initial states.
    fn commit_initial(&mut self);
    /// Lane `l`'s pending initial state as a view shows it.
    fn initial_view(&self, l: usize) -> AnyState;
    /// A sampled tick of period `h` at `at`: every lane's command (each live lane's outcome:
    /// [`LawRun::outcomes`]), and the state advanced over the tick.
    fn tick(&mut self, avx2: bool, at: &At<'_, S>, h: S, dead: &[bool; MAX_LANES]) -> Command<S>;
    /// The continuous step's start at `at`: the evaluation at the state (as for
    /// [`LawRun::tick`]), its `sgn` terms held over the step, the state derivative kept for
    /// the step's RK4.
    fn start_stage(&mut self, avx2: bool, at: &At<'_, S>, dead: &[bool; MAX_LANES]) -> Command<S>;
    /// Each live lane's outcome of the last evaluation (one call per evaluation: the lanes'
    /// errors, `e0` and held terms, which the loop needs at each).
    fn outcomes(&self, dead: &[bool; MAX_LANES], out: &mut [LaneOutcome; MAX_LANES]);
    /// RK4 of step `h`, its start: the result and the first argument from the start's
    /// derivative (`rk4_step_in_place`'s arithmetic).
    fn rk4_begin(&mut self, h: S);
    /// An RK4 stage at `at` (time `ts`): every lane's command, evaluated at the stage's
    /// argument with the held terms; each live lane's first failed check noted in `fails`
    /// unless it failed at an earlier stage.
    fn rk4_stage(
        &mut self,
        avx2: bool,
        at: &At<'_, S>,
        dead: &[bool; MAX_LANES],
        ts: f64,
        fails: &mut [StageFail; MAX_LANES],
    ) -> Command<S>;
    /// After a stage: the result plus `k` times its derivative, and (`Some(a)`) the next
    /// stage's argument, the state plus `a` times it.
    fn rk4_accumulate(&mut self, k: S, arg: Option<S>);
    /// The step's end: the state is the result.
    fn rk4_finish(&mut self);
    /// Lane `l`'s diagnostics of the last evaluation as a run's observer sees them.
    fn diag_view(&self, l: usize) -> CommonDiag;
    /// Lane `l` of the state written to a view's state.
    fn write_state(&self, l: usize, out: &mut AnyState);
}

type Kernel<S, L> = <L as EngineLaw<S>>::K;
type StateOf<S, L> = <Kernel<S, L> as LaneLaw<S>>::State;

/// Law `L`'s [`LawRun`].
pub(super) struct LawLanes<'a, S: Lane, L: EngineLaw<S>> {
    law: &'a L,
    /// The state, and the RK4's derivative, argument and result (swapped with `xc` after a
    /// tick or step): boxed, so that a swap moves pointers, not over 1 KB of lanes.
    xc: Box<StateOf<S, L>>,
    xd: Box<StateOf<S, L>>,
    xs: Box<StateOf<S, L>>,
    xn: Box<StateOf<S, L>>,
    /// Each lane's pending initial state ([`LawRun::initial`]).
    init: Box<[ScalarState<S, L>; MAX_LANES]>,
    /// What the views' diagnostics need of the state before the last evaluation.
    before: L::Before,
    /// The last evaluation, for the guards and the views (`None` before the first).
    last: Option<Tick<S, L>>,
    /// The last evaluation of the continuous loop.
    stage: Option<StageOut<S, L>>,
}

impl<'a, S: Lane, L: EngineLaw<S>> LawLanes<'a, S, L> {
    pub(super) fn new(law: &'a L) -> Self {
        let init = Box::new([L::zeros(); MAX_LANES]);
        let x = Box::new(L::gather_state(&init));
        LawLanes {
            law,
            before: L::before(&x),
            xd: x.clone(),
            xs: x.clone(),
            xn: x.clone(),
            xc: x,
            init,
            last: None,
            stage: None,
        }
    }

    /// The last evaluation's command (zero before the first).
    fn last_command(&self) -> Command<S> {
        self.last.as_ref().map_or(
            Command {
                thrust_n: S::zero(),
                torque_nm: Vector3::zeros(),
            },
            |t| t.command,
        )
    }
}

impl<S: Lane, L: EngineLaw<S>> LawRun<S> for LawLanes<'_, S, L> {
    fn begin(&self) {
        self.law.begin();
    }

    fn runner_guards(&self, l: usize) -> RunnerGuards {
        self.law.runner_guards(l)
    }

    fn initial(&mut self, l: usize, input: &LaneInput<'_, Elem<S>>) -> Result<(), ControlError> {
        let x = self.law.initial_state(l, input);
        self.init[l] = *x.as_ref().unwrap_or(&L::zeros());
        x.map(|_| ())
    }

    fn commit_initial(&mut self) {
        *self.xc = L::gather_state(&self.init);
    }

    fn initial_view(&self, l: usize) -> AnyState {
        L::any_state(&self.init[l])
    }

    fn tick(&mut self, avx2: bool, at: &At<'_, S>, h: S, dead: &[bool; MAX_LANES]) -> Command<S> {
        self.before = L::before(&self.xc);
        let bufs = TickBufs {
            x: &*self.xc,
            d: &mut *self.xd,
            xs: &mut *self.xs,
            next: &mut *self.xn,
        };
        let out = &mut self.last;
        match avx2 {
            true => law_call::tick::<true, S, L>(self.law, at, bufs, h, dead, out),
            false => law_call::tick::<false, S, L>(self.law, at, bufs, h, dead, out),
        }
        core::mem::swap(&mut self.xc, &mut self.xn);
        self.last_command()
    }

    fn start_stage(&mut self, avx2: bool, at: &At<'_, S>, dead: &[bool; MAX_LANES]) -> Command<S> {
        self.before = L::before(&self.xc);
        let (x, d, out) = (&*self.xc, &mut *self.xd, &mut self.stage);
        match avx2 {
            true => law_call::stage::<true, S, L>(self.law, at, x, None, d, dead, out),
            false => law_call::stage::<false, S, L>(self.law, at, x, None, d, dead, out),
        }
        if let Some(s) = &self.stage {
            self.last = Some(Tick::<S, L> {
                command: s.command,
                diag: s.diag,
                hold: s.hold,
                error: if s.failed { s.error } else { [None; MAX_LANES] },
            });
        }
        self.last_command()
    }

    fn outcomes(&self, dead: &[bool; MAX_LANES], out: &mut [LaneOutcome; MAX_LANES]) {
        let Some(t) = &self.last else { return };
        for l in 0..S::LANES {
            if !dead[l] {
                out[l] = LaneOutcome {
                    error: t.error[l],
                    e0: L::e0(&t.diag, l),
                    hold: L::hold_view(&t.hold, l),
                };
            }
        }
    }

    fn rk4_begin(&mut self, h: S) {
        let w = rk4_weights(h);
        self.xn.set_scaled(&self.xc, w.sixth, &self.xd);
        self.xs.set_scaled(&self.xc, w.half, &self.xd);
    }

    fn rk4_stage(
        &mut self,
        avx2: bool,
        at: &At<'_, S>,
        dead: &[bool; MAX_LANES],
        ts: f64,
        fails: &mut [StageFail; MAX_LANES],
    ) -> Command<S> {
        // The held terms of the step's start (which every step begins with).
        let hold = self.last.as_ref().map(|l| &l.hold);
        let (x, d, out) = (&*self.xs, &mut *self.xd, &mut self.stage);
        match avx2 {
            true => law_call::stage::<true, S, L>(self.law, at, x, hold, d, dead, out),
            false => law_call::stage::<false, S, L>(self.law, at, x, hold, d, dead, out),
        }
        let Some(st) = &self.stage else {
            return self.last_command();
        };
        if st.failed {
            for (f, e) in fails.iter_mut().zip(&st.error) {
                if let Some(e) = e {
                    f.get_or_insert((ts, *e));
                }
            }
        }
        st.command
    }

    fn rk4_accumulate(&mut self, k: S, arg: Option<S>) {
        self.xn.axpy(k, &self.xd);
        if let Some(a) = arg {
            self.xs.set_scaled(&self.xc, a, &self.xd);
        }
    }

    fn rk4_finish(&mut self) {
        core::mem::swap(&mut self.xc, &mut self.xn);
    }

    fn diag_view(&self, l: usize) -> CommonDiag {
        match &self.last {
            Some(t) => L::diag_view(&self.before, &t.diag, l),
            None => LaneView::zero_diag(),
        }
    }

    fn write_state(&self, l: usize, out: &mut AnyState) {
        L::write_state(&self.xc, l, out);
    }
}
