//! The position loop's scalar controller ([`PositionLoop`]: its lane kernel at width 1) and its
//! lock-step form ([`Batched`]).

use super::{
    AttitudeKernel, AttitudeLaw, FlatGuards, OfbPositionParams, PositionInput, PositionKernel,
    PositionLoopDiag, PositionLoopState,
};
use crate::batch::{Batched, MAX_LANES};
use crate::controller::{KernelLaw, KernelState, LaneLaw, RunnerGuards, prepare_scalar};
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

impl<T: Real, A: AttitudeLaw<T>> PositionLoop<T, A> {
    /// The loop with validated position gains around the (validated) attitude law, whose own
    /// thrust's tilt guard of (67) gives way to the loop's body tilt guard
    /// ([`AttitudeLaw::without_thrust_guard`]).
    pub fn new(position: OfbPositionParams<T>, attitude: A) -> Result<Self, ParamError> {
        position.validate()?;
        Ok(Self {
            kernel: PositionKernel {
                guards: FlatGuards::new(position.guard_force_min_n, position.guard_tilt_max_deg)?,
                cos_body_tilt_min: position.cos_body_tilt_min(),
                position,
                attitude: *attitude.without_thrust_guard().kernel(),
            },
            attitude,
        })
    }

    /// The position gains.
    pub fn position(&self) -> &OfbPositionParams<T> {
        &self.kernel.position
    }

    /// The attitude law, as given (the loop flies it
    /// [`without_thrust_guard`](AttitudeLaw::without_thrust_guard)).
    pub fn attitude(&self) -> &A {
        &self.attitude
    }

    /// The lane kernel (width 1).
    pub fn kernel(&self) -> &PositionKernel<T, A::Kernel> {
        &self.kernel
    }
}

impl<T: Real, A: AttitudeLaw<T>> KernelLaw<T> for PositionLoop<T, A> {
    type Kernel = PositionKernel<T, A::Kernel>;
    type Diag = PositionLoopDiag<T, A::Diag>;

    fn kernel(&self) -> &Self::Kernel {
        &self.kernel
    }

    fn diag(d: &<Self::Kernel as LaneLaw<T>>::Diag) -> Self::Diag {
        d.diag
    }

    fn declared_guards(&self) -> RunnerGuards {
        // q_d is taken in the hemisphere of q, so e0 = q·q_d ≥ 0 at every evaluation; the
        // attitude law's own guards are kept.
        KernelLaw::declared_guards(&self.attitude)
    }

    /// The loop's filters from the first position error (`r_f(0) = 0`), and the attitude law's
    /// state from its own initialisation for the first target (whose input guards it applies
    /// itself: the paper's law leaves the tilt guard to its first tick).
    fn initial(
        &self,
        input: &PositionInput<T, A::Sensed>,
    ) -> Result<KernelState<T, Self>, ControlError> {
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
            attitude: KernelLaw::initial(&self.attitude.without_thrust_guard(), &a_in)?,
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
impl<T: Real, A: AttitudeLaw<T> + Batched<T>> Batched<T> for PositionLoop<T, A> {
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
        let at = |l: usize| l.min(laws.len() - 1);
        let a: [A; MAX_LANES] =
            core::array::from_fn(|l| laws[at(l)].attitude.without_thrust_guard());
        PositionKernel {
            position: OfbPositionParams::gather_with(|l| *laws[at(l)].position()),
            guards: FlatGuards::gather_with(|l| laws[at(l)].kernel.guards),
            cos_body_tilt_min: crate::fields::GatherField::gather_field::<S>(|l| {
                laws[at(l)].kernel.cos_body_tilt_min
            }),
            attitude: A::gather(&a[..S::LANES]),
        }
    }
}
