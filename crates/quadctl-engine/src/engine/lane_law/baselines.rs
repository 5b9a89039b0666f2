//! The full-state attitude baselines on lanes: the stateless ones (from the registry) and RISE.

use super::*;

/// A stateless full-state baseline (the registry's class `stateless`).
pub(crate) struct StatelessBaseline<S: Lane, P, C> {
    pub(crate) laws: Vec<C>,
    pub(crate) kernel: P,
    pub(crate) _s: core::marker::PhantomData<S>,
}

/// The engine's law type of an attitude law of the registry, by its class (`S`: the lane type).
macro_rules! engine_law {
    (ofb, $law:ident, $params:ident, $s:ty) => {
        OfbLaw<$s>
    };
    (stateless, $law:ident, $params:ident, $s:ty) => {
        StatelessBaseline<
            $s,
            quadctl_core::registry::$params<$s>,
            quadctl_core::registry::$law<Elem<$s>>,
        >
    };
    (rise, $law:ident, $params:ident, $s:ty) => {
        RiseLaw<$s>
    };
}
pub(crate) use engine_law;

/// The [`EngineLaw`] of each stateless law of the registry.
macro_rules! stateless_batch_laws {
    ([] [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        $pose:tt) => {
        $(stateless_batch_laws!(@ $class, $params, $law, $v);)*
    };
    (@ stateless, $params:ident, $law:ident, $variant:ident) => {
        impl<S: Lane> EngineLaw<S> for engine_law!(stateless, $law, $params, S) {
            type K = quadctl_core::registry::$params<S>;
            type Before = ();

            fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
                let laws = laws(sims, |c| match c {
                    AnyLaw::$variant(c) => Some(in_precision(c, || {
                        quadctl_core::registry::$law::new(c.params().cast())
                    })),
                    _ => None,
                })?;
                let p: Vec<quadctl_core::registry::$params<Elem<S>>> =
                    laws.iter().map(|c| *c.params()).collect();
                Ok(Self {
                    kernel: quadctl_core::registry::$params::gather(&p),
                    laws,
                    _s: core::marker::PhantomData,
                })
            }
            fn kernel(&self) -> &quadctl_core::registry::$params<S> {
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
            ) -> (<quadctl_core::registry::$params<S> as LaneLaw<S>>::Prepared, Mask<S>) {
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
    (@ $class:ident, $params:ident, $law:ident, $variant:ident) => {};
}
quadctl_core::for_each_law!(stateless_batch_laws!);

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
            AnyLaw::RiseFullState(c) => {
                Some(in_precision(c, || RiseFullState::new(c.params().cast())))
            }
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
        gather_state::<S, RiseState<S>>(&x[..S::LANES])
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
