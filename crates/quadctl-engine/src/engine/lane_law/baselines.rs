//! The full-state attitude baselines on lanes: PD and SO(3) (stateless) and RISE.

use super::*;

/// A stateless full-state baseline (PD, SO(3)).
pub(crate) struct StatelessBaseline<S: Lane, P, C> {
    pub(crate) laws: Vec<C>,
    pub(crate) kernel: P,
    pub(crate) _s: core::marker::PhantomData<S>,
}

macro_rules! stateless_batch_law {
    ($params:ident, $law:ident, $variant:ident) => {
        impl<S: Lane> EngineLaw<S> for StatelessBaseline<S, $params<S>, $law<Elem<S>>> {
            type K = $params<S>;
            type Before = ();

            fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
                let laws = laws(sims, |c| match c {
                    AnyLaw::$variant(c) => Some($law::new(c.params().cast())),
                    _ => None,
                })?;
                let p: Vec<$params<Elem<S>>> = laws.iter().map(|c| *c.params()).collect();
                Ok(Self {
                    kernel: $params::gather(&p),
                    laws,
                    _s: core::marker::PhantomData,
                })
            }
            fn kernel(&self) -> &$params<S> {
                &self.kernel
            }
            fn runner_guards(&self, l: usize) -> RunnerGuards {
                at(&self.laws, l).runner_guards()
            }
            fn zeros() -> Stateless {
                Stateless
            }
            fn initial_state(
                &self,
                l: usize,
                i: &LaneInput<'_, Elem<S>>,
            ) -> Result<Stateless, ControlError> {
                at(&self.laws, l).initial_state(&full_input_scalar(i))
            }
            fn gather_state(_: &[Stateless; MAX_LANES]) -> Stateless {
                Stateless
            }
            #[inline(always)]
            fn prepare(
                &self,
                meas: &OutputMeasurement<S>,
                plant: &PlantState<S>,
                r: &FullReference<Elem<S>>,
                _: &FlatSample<Elem<S>>,
            ) -> (<$params<S> as LaneLaw<S>>::Prepared, Mask<S>) {
                self.kernel.prepare(&full_input(meas, plant, r))
            }
            fn before(_: &Stateless) {}
            fn any_state(_: &Stateless) -> AnyState {
                AnyState::Stateless
            }
            #[inline(always)]
            fn diag_view(_: &(), diag: &BaselineDiag<S>, l: usize) -> CommonDiag {
                CommonDiag::baseline(&diag.lane(l).map(to_f64))
            }
            #[inline(always)]
            fn hold_view(_: &(), _: usize) -> [f64; 4] {
                [0.0; 4]
            }
            #[inline(always)]
            fn e0(d: &BaselineDiag<S>, l: usize) -> f64 {
                to_f64(lane(d.e_q.w, l))
            }
        }
    };
}

stateless_batch_law!(PdParams, PdFullState, PdFullState);
stateless_batch_law!(GeometricParams, GeometricSo3, GeometricSo3);

/// The RISE baseline (state: the integrals ν, ν_z and e2(0)).
pub(crate) struct RiseLaw<S: Lane> {
    pub(crate) laws: Vec<RiseFullState<Elem<S>>>,
    pub(crate) kernel: RiseParams<S>,
}

impl<S: Lane> EngineLaw<S> for RiseLaw<S> {
    type K = RiseParams<S>;
    type Before = ();

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws = laws(sims, |c| match c {
            AnyLaw::RiseFullState(c) => Some(RiseFullState::new(c.params().cast())),
            _ => None,
        })?;
        let p: Vec<RiseParams<Elem<S>>> = laws.iter().map(|c| *c.params()).collect();
        Ok(Self {
            kernel: RiseParams::gather(&p),
            laws,
        })
    }
    fn kernel(&self) -> &RiseParams<S> {
        &self.kernel
    }
    fn runner_guards(&self, l: usize) -> RunnerGuards {
        at(&self.laws, l).runner_guards()
    }
    fn zeros() -> RiseState<Elem<S>> {
        RiseState::zeros()
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, Elem<S>>,
    ) -> Result<RiseState<Elem<S>>, ControlError> {
        at(&self.laws, l).initial_state(&full_input_scalar(i))
    }
    fn gather_state(x: &[RiseState<Elem<S>>; MAX_LANES]) -> RiseState<S> {
        RiseState {
            nu: Vector3::from_fn(|i, _| gather(|l| x[l].nu[i])),
            nu_z: gather(|l| x[l].nu_z),
            e2_0: Vector3::from_fn(|i, _| gather(|l| x[l].e2_0[i])),
            e2z_0: gather(|l| x[l].e2z_0),
        }
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        r: &FullReference<Elem<S>>,
        _: &FlatSample<Elem<S>>,
    ) -> (RisePrepared<S>, Mask<S>) {
        self.kernel.prepare(&full_input(meas, plant, r))
    }
    fn before(_: &RiseState<S>) {}
    fn any_state(state: &RiseState<Elem<S>>) -> AnyState {
        AnyState::Rise(state.map(to_f64))
    }
    #[inline(always)]
    fn diag_view(_: &(), diag: &BaselineDiag<S>, l: usize) -> CommonDiag {
        CommonDiag::baseline(&diag.lane(l).map(to_f64))
    }
    #[inline(always)]
    fn hold_view(hold: &RiseHold<S>, l: usize) -> [f64; 4] {
        hold4(&hold.attitude, hold.altitude, |x| to_f64(lane(x, l)))
    }
    #[inline(always)]
    fn e0(d: &BaselineDiag<S>, l: usize) -> f64 {
        to_f64(lane(d.e_q.w, l))
    }
}
