//! The laws the lock-step engine ([`crate::batch`]) flies: each law's lane kernel
//! ([`LaneLaw`], the code its scalar controller runs at width 1) with what the engine needs
//! around it — the runs' own scalar laws (initial state, runner guards), the kernel's input from
//! the lanes' measurement and state, and what a run's observer is shown. One impl per law; the
//! engine's loop is written once over [`EngineLaw`].

use nalgebra::SVector;
use nalgebra::Vector3;
use quadctl_core::baseline::px4::{Px4Cascade, Px4Diag};
use quadctl_core::baseline::rise::{RiseFullState, RiseHold, RiseParams, RisePrepared, RiseState};
use quadctl_core::baseline::se3::{LeeSe3, Se3Diag, Se3Input};
use quadctl_core::baseline::{BaselineDiag, FullReference, FullStateInput};
use quadctl_core::batch::{Batched, MAX_LANES, OfbBatch};
use quadctl_core::controller::{LaneStage, LaneState, gather_state};
use quadctl_core::measurement::Measurement;
use quadctl_core::ode::{OdeState, Stateless};
use quadctl_core::ofb::params::NN_HIDDEN;
use quadctl_core::ofb::{
    OfbDiag, OfbInput, OfbState, OutputMeasurement, SwitchHold, TrackingReference, Xian2015Ofb,
    Xian2015Params,
};
use quadctl_core::position::{
    AttitudeLaw, FlatSample, PositionInput, PositionKernel, PositionLoop,
};
use quadctl_core::scalar::Real;
use quadctl_core::scalar::{Lane, Mask, lane, to_f64, v3};
use quadctl_core::{ControlError, Controller, LaneLaw, PerLane, Quat, RunnerGuards};

use crate::Simulation;
use crate::law::{AnyLaw, AnyState, CommonDiag, PoseDiag};
use crate::plant::PlantState;

mod baselines;
mod ofb;
mod pose;
mod pose_view;

pub(crate) use baselines::*;
pub(crate) use ofb::*;
pub(crate) use pose::*;
pub(crate) use pose_view::*;

/// The element type of a lane scalar.
pub(crate) type Elem<S> = <S as nalgebra::SimdValue>::Element;

/// A law's per-lane state at the scalar type.
pub(crate) type ScalarState<S, L> =
    <<<L as EngineLaw<S>>::K as LaneLaw<S>>::State as PerLane<S>>::Scalar;

/// What one lane knows at an instant, at the batch's precision: its measurement, its true state
/// (full-state laws read ω and ż from it) and the shared reference.
pub(crate) struct LaneInput<'a, T> {
    pub meas: OutputMeasurement<T>,
    pub plant: &'a PlantState<T>,
    pub reference: &'a FullReference<T>,
    /// The flat reference of a position trajectory (a constant hover at the origin without one).
    pub flat: &'a FlatSample<T>,
}

/// A law the lock-step engine flies (see the module docs).
pub(crate) trait EngineLaw<S: Lane>: Sized {
    /// The lane kernel.
    type K: LaneLaw<S>;
    /// What the view's diagnostics need of the state before a tick (OFB: `e_f`, `e_fz`).
    type Before: Copy;

    /// The law of one to `S::LANES` runs, all of this law (padding repeats the last run).
    fn new(sims: &[Simulation]) -> Result<Self, &'static str>;
    fn kernel(&self) -> &Self::K;
    /// Run `l`'s runner-level guards (the law's declaration).
    fn runner_guards(&self, l: usize) -> RunnerGuards;
    /// A placeholder state (the value of a lane whose law rejected its start).
    fn zeros() -> ScalarState<S, Self>;
    /// Run `l`'s initial state by its own scalar law.
    fn initial_state(
        &self,
        l: usize,
        input: &LaneInput<'_, Elem<S>>,
    ) -> Result<ScalarState<S, Self>, ControlError>;
    /// Lane `l` of the result is `x[l]`.
    fn gather_state(x: &[ScalarState<S, Self>; MAX_LANES]) -> <Self::K as LaneLaw<S>>::State;
    /// The kernel's input and prepared terms for all lanes.
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        reference: &FullReference<Elem<S>>,
        flat: &FlatSample<Elem<S>>,
    ) -> (<Self::K as LaneLaw<S>>::Prepared, Mask<S>);
    /// [`EngineLaw::prepare`] at step `k` of the run (a law may reuse what another batch on this
    /// thread computed at the same step from the same shared values).
    #[inline(always)]
    fn prepare_at(
        &self,
        _k: u64,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        reference: &FullReference<Elem<S>>,
        flat: &FlatSample<Elem<S>>,
    ) -> (<Self::K as LaneLaw<S>>::Prepared, Mask<S>) {
        self.prepare(meas, plant, reference, flat)
    }
    /// Before the first step of a run, on the thread that flies it.
    fn begin(&self) {}
    fn before(x: &<Self::K as LaneLaw<S>>::State) -> Self::Before;
    /// Lane `l`'s diagnostics as a run's observer sees them (read from the lanes directly,
    /// not through a lane's struct).
    fn diag_view(
        before: &Self::Before,
        diag: &<Self::K as LaneLaw<S>>::Diag,
        l: usize,
    ) -> CommonDiag;
    /// Lane `l`'s held terms as a run's observer sees them (attitude axes 1–3, altitude).
    fn hold_view(hold: &<Self::K as LaneLaw<S>>::Hold, l: usize) -> [f64; 4];
    /// Lane `l`'s `e0` of (8) (the runner's sign-flip guard reads it at every evaluation).
    fn e0(diag: &<Self::K as LaneLaw<S>>::Diag, l: usize) -> f64;
    /// A lane's state as a run's observer sees it.
    fn any_state(state: &ScalarState<S, Self>) -> AnyState;
    /// Lane `l` of `x` written to a view's state (in place where the law can).
    #[inline(always)]
    fn write_state(x: &<Self::K as LaneLaw<S>>::State, l: usize, out: &mut AnyState) {
        *out = Self::any_state(&x.lane(l));
    }
}

/// The full-state input of every lane: measured q, z; true ω, ż; the shared reference.
fn full_input<S: Lane>(
    m: &OutputMeasurement<S>,
    x: &PlantState<S>,
    r: &FullReference<Elem<S>>,
) -> FullStateInput<S> {
    FullStateInput::new(&x.measured(m), r.map(S::splat))
}

fn full_input_scalar<T: Copy + nalgebra::Scalar>(i: &LaneInput<'_, T>) -> FullStateInput<T> {
    FullStateInput::new(&i.plant.measured(&i.meas), *i.reference)
}

#[inline(always)]
fn hold4<T: Copy + nalgebra::Scalar>(a: &Vector3<T>, z: T, f: impl Fn(T) -> f64) -> [f64; 4] {
    [f(a[0]), f(a[1]), f(a[2]), f(z)]
}

/// Run `l`'s law (a padding lane is the last run's).
#[inline]
fn at<C>(laws: &[C], l: usize) -> &C {
    &laws[l.min(laws.len() - 1)]
}

/// A run's law `law` (`f64`) as the law type `M` of the batch's precision: the law itself when
/// `M` is its type (it was validated when its scenario was built), else `cast()`, its params
/// rounded and validated again (a gain may not fit `f32`).
fn in_precision<L: Copy + 'static, M: Copy + 'static>(
    law: &L,
    cast: impl FnOnce() -> Result<M, quadctl_core::ParamError>,
) -> Result<M, quadctl_core::ParamError> {
    match (law as &dyn core::any::Any).downcast_ref::<M>() {
        Some(same) => Ok(*same),
        None => cast(),
    }
}

/// Each run's law in the batch's precision ([`in_precision`]).
fn laws<L>(
    sims: &[Simulation],
    pick: impl Fn(&AnyLaw) -> Option<Result<L, quadctl_core::ParamError>>,
) -> Result<Vec<L>, &'static str> {
    sims.iter()
        .map(|s| match pick(&s.controller) {
            Some(Ok(l)) => Ok(l),
            Some(Err(_)) => Err("the controller parameters do not fit the precision"),
            None => Err("runs differ in controller.kind"),
        })
        .collect()
}
