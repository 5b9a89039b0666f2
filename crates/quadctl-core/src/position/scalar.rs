//! The position loop's scalar controller ([`PositionLoop`]: its lane kernel at width 1) and its
//! lock-step form ([`Batched`]).

use super::{
    AttitudeKernel, AttitudeLaw, FlatGuards, OfbPositionParams, PositionInput, PositionKernel,
    PositionLoopDiag, PositionLoopHold, PositionLoopState, PositionPrepared,
};
use crate::batch::{Batched, MAX_LANES};
use crate::controller::{
    Controller, Eval, HeldTick, LaneLaw, PerLane, RunnerGuards, eval_scalar, held_tick_scalar,
    prepare_scalar,
};
use crate::error::{ControlError, ParamError};
use crate::scalar::{Lane, Real};

/// The output-feedback position loop around the attitude law `A` (see the module docs).
///
/// ```
/// use quadctl_core::nalgebra::{SMatrix, Vector3};
/// use quadctl_core::ofb::{OutputMeasurement, Xian2015Ofb, Xian2015Params};
/// use quadctl_core::position::{FlatSample, OfbPositionParams, PositionInput, PositionLoop};
/// use quadctl_core::{Quat, Sampled};
///
/// let vbar = SMatrix::from_fn(|i, k| ((i + 2 * k) % 5) as f64 / 5.0 - 0.4);
/// let attitude = Xian2015Ofb::new(Xian2015Params::paper(vbar))?;
/// let mut ctl = Sampled::new(PositionLoop::new(OfbPositionParams::paper_like(2.0), attitude)?);
/// let input = PositionInput {
///     p_m: Vector3::new(0.0, 0.0, 1.0),
///     sensed: OutputMeasurement { q: Quat::identity(), z_m: 1.0 }, // no velocity, no ω
///     reference: FlatSample::hover(Vector3::new(0.5, 0.0, 1.0), 0.0),
/// };
/// let tick = ctl.step(&input, 1e-3).expect("inside the guards");
/// // Half a metre short in x: the loop asks for thrust ≈ m g and the target leans towards +x.
/// assert!((tick.command.thrust_n - 2.0 * 9.81).abs() < 10.0);
/// assert!(tick.diag.force_n.x > 0.0);
/// # Ok::<(), quadctl_core::ParamError>(())
/// ```
#[derive(Clone, Copy, Debug)]
pub struct PositionLoop<T, A: AttitudeLaw<T>>
where
    T: Real,
{
    kernel: PositionKernel<T, A::Kernel>,
    attitude: A,
}

impl<T: Real, A: AttitudeLaw<T>> PositionLoop<T, A>
where
    <A::Kernel as LaneLaw<T>>::Hold: PerLane<T>,
{
    /// The loop with validated position gains around the (validated) attitude law.
    pub fn new(position: OfbPositionParams<T>, attitude: A) -> Result<Self, ParamError> {
        position.validate()?;
        Ok(Self {
            kernel: PositionKernel {
                guards: FlatGuards::new(position.guard_force_min_n, position.guard_tilt_max_deg)?,
                position,
                attitude: *attitude.kernel(),
            },
            attitude,
        })
    }

    /// The position gains.
    pub fn position(&self) -> &OfbPositionParams<T> {
        &self.kernel.position
    }

    /// The attitude law.
    pub fn attitude(&self) -> &A {
        &self.attitude
    }

    /// The lane kernel (width 1).
    pub fn kernel(&self) -> &PositionKernel<T, A::Kernel> {
        &self.kernel
    }
}

impl<T: Real, A: AttitudeLaw<T>> Controller<T> for PositionLoop<T, A>
where
    <A::Kernel as LaneLaw<T>>::Hold: PerLane<T>,
{
    type Input = PositionInput<T, A::Sensed>;
    type State = PositionLoopState<T, A::State>;
    type Hold =
        PositionLoopHold<T, <A::Kernel as LaneLaw<T>>::Hold, <A::Kernel as LaneLaw<T>>::Prepared>;
    type Diag = PositionLoopDiag<T, A::Diag>;
    type Prepared = PositionPrepared<T, A::Sensed>;

    fn runner_guards(&self) -> RunnerGuards {
        // q_d is taken in the hemisphere of q, so e0 = q·q_d ≥ 0 at every evaluation; the
        // attitude law's own guards are kept.
        self.attitude.runner_guards()
    }

    /// The loop's filters from the first position error (`r_f(0) = 0`), and the attitude law's
    /// state from its own initialisation for the first target (whose input guards it applies
    /// itself: the paper's law leaves the tilt guard to its first tick).
    fn initial_state(&self, input: &Self::Input) -> Result<Self::State, ControlError> {
        let k = &self.kernel;
        let pre = prepare_scalar(k, input)?;
        let position = k.position.initial_state(&pre.e_m);
        let signs = k.position.hold(&position, &pre.e_m);
        let t = k.target(&position, &pre, &signs);
        if let Some(e) = k.map_error(&t, 0) {
            return Err(e);
        }
        let a_in = <A::Kernel as AttitudeKernel<T>>::input(&input.sensed, &t.map.target);
        Ok(PositionLoopState {
            position,
            attitude: self.attitude.initial_state(&a_in)?,
        })
    }

    fn hold(&self, x: &Self::State, pre: &Self::Prepared) -> Self::Hold {
        self.kernel.hold(x, pre)
    }

    fn prepare(&self, input: &Self::Input) -> Result<Self::Prepared, ControlError> {
        prepare_scalar(&self.kernel, input)
    }

    fn eval_prepared(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
    ) -> Result<Eval<T, Self::State, Self::Diag>, ControlError> {
        let e = eval_scalar(&self.kernel, x, pre, hold)?;
        Ok(Eval {
            command: e.command,
            derivative: e.derivative,
            diag: e.diag.diag,
        })
    }

    fn held_tick(
        &self,
        x: &Self::State,
        pre: &Self::Prepared,
        hold: &Self::Hold,
        h: T,
    ) -> Result<HeldTick<T, Self::Diag, Self::State>, ControlError> {
        let t = held_tick_scalar(&self.kernel, x, pre, hold, h)?;
        Ok(HeldTick {
            command: t.command,
            diag: t.diag.diag,
            next: t.next,
        })
    }
}

impl<T: Real, A: AttitudeLaw<T> + PartialEq> PartialEq for PositionLoop<T, A> {
    fn eq(&self, o: &Self) -> bool {
        self.kernel == o.kernel && self.attitude == o.attitude
    }
}

/// The loop's gains per lane; its switching kinds and the attitude law's shared settings are
/// shared.
impl<T: Real, A: AttitudeLaw<T> + Batched<T>> Batched<T> for PositionLoop<T, A>
where
    <A::Kernel as LaneLaw<T>>::Hold: PerLane<T>,
{
    type Lanes<S: Lane> = PositionKernel<S, <A as Batched<T>>::Lanes<S>>;
    fn differ(laws: &[Self]) -> Option<&'static str> {
        let p0 = laws[0].position();
        for l in laws {
            if !l.position().lateral_switch.same_kind(&p0.lateral_switch) {
                return Some("controller.position.lateral_switch");
            }
            if !l.position().vertical_switch.same_kind(&p0.vertical_switch) {
                return Some("controller.position.vertical_switch");
            }
        }
        let a: [A; MAX_LANES] = core::array::from_fn(|l| laws[l.min(laws.len() - 1)].attitude);
        A::differ(&a[..laws.len().min(MAX_LANES)])
    }
    fn gather<S: Lane + nalgebra::SimdValue<Element = T>>(laws: &[Self]) -> Self::Lanes<S> {
        let a: [A; MAX_LANES] = core::array::from_fn(|l| laws[l.min(laws.len() - 1)].attitude);
        PositionKernel {
            position: OfbPositionParams::gather(laws, |q| *q.position()),
            guards: FlatGuards::gather(laws, |q| q.kernel.guards),
            attitude: A::gather(&a[..S::LANES]),
        }
    }
}
