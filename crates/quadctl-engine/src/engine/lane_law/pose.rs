//! The full-pose laws (the position loop around an attitude law, Lee et al.'s SE(3), the PX4
//! cascade) on lanes: each law's lane kernel ([`Batched::Lanes`]), all of them as one kernel
//! type ([`PoseKernel`]), so that the engine's loop is compiled once per lane type for them
//! all.

use super::*;

/// The position loop's [`PoseAttitude`] of each stateless law of the registry (no held terms),
/// and the full-pose laws' types: [`PoseAny`] (the runs' scalar laws), [`PoseKernel`] (their lane
/// kernels) and what the kernels compute, per law.
macro_rules! pose_laws {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $($rest:tt)*)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $($frest:tt)*)),*]
    ) => {
        $(pose_laws!(@ $class, $law);)*

        /// Each full-pose law's scalar controller.
        #[allow(non_camel_case_types)]
        mod scalar_law {
            use super::*;
            $(pub(crate) type $pv<T> = PositionLoop<T, quadctl_core::registry::$law<T>>;)*
            $(pub(crate) type $fv<T> = quadctl_core::registry::$flaw<T>;)*
        }

        /// Each full-pose law's lane kernel.
        mod lane_kernel {
            use super::*;
            $(pub(crate) type $pv<S> =
                PositionKernel<S, <quadctl_core::registry::$law<f64> as Batched<f64>>::Lanes<S>>;)*
            $(pub(crate) type $fv<S> =
                <quadctl_core::registry::$flaw<f64> as Batched<f64>>::Lanes<S>;)*
        }

        pose_any!($($pv[position],)* $($fv[full]),*);

        impl<T: Real> PoseAny<T> {
            /// The full-pose law of a run, if it flies one, in this precision (its params
            /// rounded and validated again when it is not `f64`).
            pub(crate) fn of(law: &AnyLaw) -> Option<Result<Self, quadctl_core::ParamError>> {
                Some(match law {
                    $(AnyLaw::$pv(c) => in_precision(c, || {
                        PositionLoop::new(
                            c.position().cast(),
                            quadctl_core::registry::$law::new(c.attitude().params().cast())?,
                        )
                    })
                    .map(PoseAny::$pv),)*
                    $(AnyLaw::$fv(c) => in_precision(c, || {
                        quadctl_core::registry::$flaw::new(c.params().cast())
                    })
                    .map(PoseAny::$fv),)*
                    _ => return None,
                })
            }
        }
    };
    (@ stateless, $law:ident) => {
        full_state_pose_attitude!(quadctl_core::registry::$law);
    };
    (@ $class:ident, $law:ident) => {};
}

/// The lanes' canonical measurement and the flat reference: a full-pose kernel's input.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PoseLaneInput<S: Lane> {
    pub m: Measurement<S>,
    pub flat: FlatSample<S>,
}

/// A state, held terms or prepared input of another law than the kernel's (a programming error
/// of the engine, reported, never a panic).
pub(super) fn pose_mismatch() -> ControlError {
    ControlError::NonFinite {
        term: quadctl_core::Term::State,
    }
}

/// A kernel's input of each kind of full-pose law.
macro_rules! pose_input {
    (position, $i:expr) => {
        PositionInput {
            p_m: $i.m.p_m,
            sensed: quadctl_core::measurement::Sensed::sensed(&$i.m),
            reference: $i.flat,
        }
    };
    (full, $i:expr) => {
        Se3Input::new(&$i.m, $i.flat)
    };
}

/// `e0` of (8) of a kernel's diagnostics of each kind.
macro_rules! pose_e0 {
    (position, $d:expr) => {
        $d.diag.attitude.e_q.w
    };
    (full, $d:expr) => {
        $d.e_q.w
    };
}

/// Every full-pose law as one scalar controller enum ([`PoseAny`]: initial states, runner
/// guards) and one lane kernel ([`PoseKernel`]), each variant a law: `V[kind]`, its scalar law
/// `scalar_law::V<T>` and its kernel `lane_kernel::V<S>`, `kind` the input it takes (`position`
/// or `full`).
macro_rules! pose_any {
    ($($v:ident[$kind:ident]),* $(,)?) => {
        /// A full-pose law (one of the position loops, SE(3), the PX4-style cascade).
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseAny<T: Real> { $($v(scalar_law::$v<T>)),* }

        /// The state of a [`PoseAny`] (`None`: the placeholder of a lane whose law rejected its
        /// start).
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseState<T: Real> {
            $($v(<scalar_law::$v<T> as Controller<T>>::State),)* None
        }

        impl<T: Real> PoseState<T> {
            /// As an observer's view shows it.
            pub(crate) fn any(&self) -> AnyState {
                match self {
                    $(PoseState::$v(x) => {
                        <scalar_law::$v<T> as PoseController<T>>::any_state(x)
                    })*
                    PoseState::None => AnyState::Stateless,
                }
            }
        }

        impl<T: Real> PoseAny<T> {
            fn runner_guards(&self) -> RunnerGuards {
                match self { $(PoseAny::$v(c) => c.runner_guards()),* }
            }
            fn initial_state(&self, i: &LaneInput<'_, T>) -> Result<PoseState<T>, ControlError> {
                let i = PoseLaneInput { m: i.plant.measured(&i.meas), flat: *i.flat };
                Ok(match self {
                    $(PoseAny::$v(c) => PoseState::$v(c.initial_state(&pose_input!($kind, i))?)),*
                })
            }
            fn same_law(&self, o: &Self) -> bool {
                core::mem::discriminant(self) == core::mem::discriminant(o)
            }
        }

        /// The full-pose laws' lane kernels, one variant per law.
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseKernel<S: Lane> { $($v(lane_kernel::$v<S>)),* }

        /// The state of a [`PoseKernel`] (`None`: another law's, never made).
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseLaneState<S: Lane> { $($v(<lane_kernel::$v<S> as LaneLaw<S>>::State),)* None }

        /// The held terms of a [`PoseKernel`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseLaneHold<S: Lane> { $($v(<lane_kernel::$v<S> as LaneLaw<S>>::Hold),)* None }

        /// The prepared input of a [`PoseKernel`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseLanePrepared<S: Lane> {
            $($v(<lane_kernel::$v<S> as LaneLaw<S>>::Prepared)),*
        }

        /// The diagnostics of a [`PoseKernel`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseLaneDiag<S: Lane> { $($v(<lane_kernel::$v<S> as LaneLaw<S>>::Diag),)* None }

        impl<S: Lane> OdeState<S> for PoseLaneState<S> {
            #[inline(always)]
            fn add_scaled(&self, k: S, d: &Self) -> Self {
                match (self, d) {
                    $((PoseLaneState::$v(a), PoseLaneState::$v(b)) => {
                        PoseLaneState::$v(OdeState::<S>::add_scaled(a, k, b))
                    })*
                    _ => PoseLaneState::None,
                }
            }
            #[inline(always)]
            fn set_scaled(&mut self, x: &Self, k: S, d: &Self) {
                match (&mut *self, x, d) {
                    $((PoseLaneState::$v(o), PoseLaneState::$v(a), PoseLaneState::$v(b)) => {
                        OdeState::<S>::set_scaled(o, a, k, b)
                    })*
                    _ => *self = x.add_scaled(k, d),
                }
            }
            #[inline(always)]
            fn axpy(&mut self, k: S, d: &Self) {
                match (&mut *self, d) {
                    $((PoseLaneState::$v(o), PoseLaneState::$v(b)) => {
                        OdeState::<S>::axpy(o, k, b)
                    })*
                    _ => *self = PoseLaneState::None,
                }
            }
        }

        impl<S: Lane> PerLane<S> for PoseLaneState<S> {
            type Scalar = PoseState<Elem<S>>;
            #[inline(always)]
            fn lane(&self, l: usize) -> PoseState<Elem<S>> {
                match self {
                    $(PoseLaneState::$v(x) => PoseState::$v(PerLane::<S>::lane(x, l)),)*
                    PoseLaneState::None => PoseState::None,
                }
            }
        }

        impl<S: Lane> LaneState<S> for PoseLaneState<S> {
            #[inline(always)]
            fn select(&self, m: Mask<S>, o: &Self) -> Self {
                match (self, o) {
                    $((PoseLaneState::$v(a), PoseLaneState::$v(b)) => {
                        PoseLaneState::$v(LaneState::<S>::select(a, m, b))
                    })*
                    _ => PoseLaneState::None,
                }
            }
            fn splat(x: &PoseState<Elem<S>>) -> Self {
                match x {
                    $(PoseState::$v(x) => PoseLaneState::$v(LaneState::<S>::splat(x)),)*
                    PoseState::None => PoseLaneState::None,
                }
            }
        }

        impl<S: Lane> PerLane<S> for PoseLaneHold<S> {
            type Scalar = [f64; 4];
            #[inline(always)]
            fn lane(&self, l: usize) -> [f64; 4] {
                match self {
                    $(PoseLaneHold::$v(h) => PoseHoldView::view(&PerLane::<S>::lane(h, l)),)*
                    PoseLaneHold::None => [0.0; 4],
                }
            }
        }

        impl<S: Lane> PerLane<S> for PoseLaneDiag<S> {
            type Scalar = CommonDiag;
            #[inline(always)]
            fn lane(&self, l: usize) -> CommonDiag {
                match self {
                    $(PoseLaneDiag::$v(d) => {
                        <scalar_law::$v<Elem<S>> as PoseController<Elem<S>>>::view(
                            &PerLane::<S>::lane(d, l),
                        )
                    })*
                    // A failed lane stops at this evaluation; its view is not shown again.
                    PoseLaneDiag::None => CommonDiag::baseline(&BaselineDiag {
                        e_q: Quat::identity(),
                        e_z_m: 0.0,
                        u_eq_n: 0.0,
                        tilt: 1.0,
                    }),
                }
            }
        }

        impl<S: Lane> PoseLaneDiag<S> {
            /// Lane `l`'s `e0` of (8).
            #[inline(always)]
            fn e0(&self, l: usize) -> f64 {
                match self {
                    $(PoseLaneDiag::$v(d) => to_f64(lane(pose_e0!($kind, d), l)),)*
                    PoseLaneDiag::None => 1.0,
                }
            }
        }

        /// Another law's stage (never reached: one law per batch), failed.
        fn mismatched<S: Lane>() -> LaneStage<S, PoseLaneDiag<S>> {
            LaneStage {
                command: quadctl_core::Command {
                    thrust_n: S::zero(),
                    torque_nm: Vector3::zeros(),
                },
                diag: PoseLaneDiag::None,
                state_sum: quadctl_core::scalar::c(f64::NAN),
            }
        }

        impl<S: Lane> LaneLaw<S> for PoseKernel<S> {
            type Input = PoseLaneInput<S>;
            type State = PoseLaneState<S>;
            type Hold = PoseLaneHold<S>;
            type Diag = PoseLaneDiag<S>;
            type Prepared = PoseLanePrepared<S>;

            #[inline(always)]
            fn prepare(&self, i: &PoseLaneInput<S>) -> (PoseLanePrepared<S>, Mask<S>) {
                match self {
                    $(PoseKernel::$v(k) => {
                        let (p, ok) = outlined::prepare(k, &pose_input!($kind, i));
                        (PoseLanePrepared::$v(p), ok)
                    })*
                }
            }
            fn prepare_error(&self, pre: &PoseLanePrepared<S>, l: usize) -> Option<ControlError> {
                match (self, pre) {
                    $((PoseKernel::$v(k), PoseLanePrepared::$v(p)) => k.prepare_error(p, l),)*
                    _ => Some(pose_mismatch()),
                }
            }
            fn stage_error(
                &self,
                st: &LaneStage<S, PoseLaneDiag<S>>,
                l: usize,
            ) -> Option<ControlError> {
                match (self, &st.diag) {
                    $((PoseKernel::$v(k), PoseLaneDiag::$v(d)) => k.stage_error(
                        &LaneStage { command: st.command, diag: *d, state_sum: st.state_sum },
                        l,
                    ),)*
                    _ => Some(pose_mismatch()),
                }
            }
            #[inline(always)]
            fn hold(&self, x: &PoseLaneState<S>, pre: &PoseLanePrepared<S>) -> PoseLaneHold<S> {
                match (self, x, pre) {
                    $((PoseKernel::$v(k), PoseLaneState::$v(x), PoseLanePrepared::$v(p)) => {
                        PoseLaneHold::$v(outlined::hold(k, x, p))
                    })*
                    _ => PoseLaneHold::None,
                }
            }
            #[inline(always)]
            fn stage(
                &self,
                x: &PoseLaneState<S>,
                pre: &PoseLanePrepared<S>,
                hold: &PoseLaneHold<S>,
                d: &mut PoseLaneState<S>,
            ) -> LaneStage<S, PoseLaneDiag<S>> {
                if core::mem::discriminant(x) != core::mem::discriminant(d) {
                    *d = *x;
                }
                match (self, x, pre, hold, d) {
                    $((
                        PoseKernel::$v(k),
                        PoseLaneState::$v(x),
                        PoseLanePrepared::$v(p),
                        PoseLaneHold::$v(h),
                        PoseLaneState::$v(d),
                    ) => {
                        let st = outlined::stage(k, x, p, h, d);
                        LaneStage {
                            command: st.command,
                            diag: PoseLaneDiag::$v(st.diag),
                            state_sum: st.state_sum,
                        }
                    })*
                    _ => mismatched(),
                }
            }
            #[allow(clippy::too_many_arguments)]
            #[inline(always)]
            fn held_tick(
                &self,
                x: &PoseLaneState<S>,
                pre: &PoseLanePrepared<S>,
                hold: &PoseLaneHold<S>,
                h: S,
                d: &mut PoseLaneState<S>,
                xs: &mut PoseLaneState<S>,
                next: &mut PoseLaneState<S>,
                mut seen: impl FnMut(&LaneStage<S, PoseLaneDiag<S>>),
            ) -> LaneStage<S, PoseLaneDiag<S>> {
                let same = |a: &PoseLaneState<S>| {
                    core::mem::discriminant(a) == core::mem::discriminant(x)
                };
                if !(same(d) && same(xs) && same(next)) {
                    (*d, *xs, *next) = (*x, *x, *x);
                }
                match (self, x, pre, hold, d, xs, next) {
                    $((
                        PoseKernel::$v(k),
                        PoseLaneState::$v(x),
                        PoseLanePrepared::$v(p),
                        PoseLaneHold::$v(hl),
                        PoseLaneState::$v(d),
                        PoseLaneState::$v(xs),
                        PoseLaneState::$v(next),
                    ) => {
                        let st = outlined::held_tick(
                            k,
                            x,
                            p,
                            hl,
                            h,
                            [d, xs, next],
                            &mut |st| seen(&LaneStage {
                                command: st.command,
                                diag: PoseLaneDiag::$v(st.diag),
                                state_sum: st.state_sum,
                            }),
                        );
                        LaneStage {
                            command: st.command,
                            diag: PoseLaneDiag::$v(st.diag),
                            state_sum: st.state_sum,
                        }
                    })*
                    _ => {
                        let st = mismatched();
                        seen(&st);
                        st
                    }
                }
            }
        }

        impl<S: Lane> PoseKernel<S> {
            /// The kernel of the runs' laws `laws` (all one law, not differing in a shared
            /// setting: the error names it).
            fn gather(laws: &[PoseAny<Elem<S>>]) -> Result<Self, &'static str> {
                match laws[0] {
                    $(PoseAny::$v(_) => {
                        let v: Vec<_> = laws
                            .iter()
                            .filter_map(|l| match l {
                                PoseAny::$v(c) => Some(*c),
                                #[allow(unreachable_patterns)]
                                _ => None,
                            })
                            .collect();
                        if let Some(key) = Batched::differ(&v) {
                            return Err(key);
                        }
                        Ok(PoseKernel::$v(Batched::gather::<S>(&v)))
                    })*
                }
            }
        }
    };
}

quadctl_core::for_each_law!(pose_laws!);

/// Each full-pose kernel's calls, never inlined: compiled once per kernel, lane type and
/// instruction set, not into the law's tick and stage functions (`batch::law_call`), which would
/// hold each kernel five times over. `seen` is behind `dyn` (a closure's type is its caller's).
/// The AVX2 copy runs in the loop's AVX2 copy ([`outlined::Avx2`], set by it), the baseline copy
/// elsewhere (a run with `portable`, or a CPU without AVX2); the same bits either way.
pub(crate) mod outlined {
    // Without x86-64 there is no AVX2 copy, so nothing sets the flag.
    #![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
    use super::*;
    use std::cell::Cell;

    thread_local! {
        static AVX2: Cell<bool> = const { Cell::new(false) };
    }

    /// While alive, this thread's full-pose kernels run their AVX2 copies. Made only by the
    /// loop's AVX2 copy, which runs only where the CPU has AVX2.
    pub(crate) struct Avx2 {
        before: bool,
    }

    impl Avx2 {
        /// # Safety
        /// The CPU must support AVX2.
        pub(crate) unsafe fn enable() -> Self {
            Avx2 {
                before: AVX2.with(|a| a.replace(true)),
            }
        }
    }

    impl Drop for Avx2 {
        fn drop(&mut self) {
            AVX2.with(|a| a.set(self.before));
        }
    }

    #[inline(always)]
    fn avx2() -> bool {
        cfg!(target_arch = "x86_64") && AVX2.with(|a| a.get())
    }

    /// `$name` calling `$body` in a baseline or an AVX2 copy, neither inlined.
    macro_rules! per_isa {
        (
            $(#[$doc:meta])*
            fn $name:ident / $base:ident / $avx:ident
            <$($g:ident: $b:path),*> ($($arg:ident: $ty:ty),*) -> $ret:ty $body:block
        ) => {
            $(#[$doc])*
            #[inline(always)]
            pub(super) fn $name<$($g: $b),*>($($arg: $ty),*) -> $ret {
                #[cfg(target_arch = "x86_64")]
                if avx2() {
                    // SAFETY: set only by `Avx2::enable`, whose caller checked the CPU.
                    return unsafe { $avx::<$($g),*>($($arg),*) };
                }
                $base::<$($g),*>($($arg),*)
            }

            #[inline(never)]
            fn $base<$($g: $b),*>($($arg: $ty),*) -> $ret $body

            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[inline(never)]
            unsafe fn $avx<$($g: $b),*>($($arg: $ty),*) -> $ret $body
        };
    }

    per_isa! {
        fn prepare / prepare_base / prepare_avx2 <S: Lane, K: LaneLaw<S>>
            (k: &K, i: &K::Input) -> (K::Prepared, Mask<S>) {
            k.prepare(i)
        }
    }

    per_isa! {
        fn hold / hold_base / hold_avx2 <S: Lane, K: LaneLaw<S>>
            (k: &K, x: &K::State, p: &K::Prepared) -> K::Hold {
            k.hold(x, p)
        }
    }

    per_isa! {
        fn stage / stage_base / stage_avx2 <S: Lane, K: LaneLaw<S>>
            (k: &K, x: &K::State, p: &K::Prepared, h: &K::Hold, d: &mut K::State)
            -> LaneStage<S, K::Diag> {
            k.stage(x, p, h, d)
        }
    }

    /// What a tick shows each of its evaluations to.
    pub(super) type Seen<'a, S, D> = dyn FnMut(&LaneStage<S, D>) + 'a;

    per_isa! {
        /// [`LaneLaw::held_tick`] with the buffers `[d, xs, next]`.
        fn held_tick / held_tick_base / held_tick_avx2 <S: Lane, K: LaneLaw<S>> (
            k: &K,
            x: &K::State,
            p: &K::Prepared,
            hl: &K::Hold,
            h: S,
            bufs: [&mut K::State; 3],
            seen: &mut Seen<'_, S, K::Diag>
        ) -> LaneStage<S, K::Diag> {
            let [d, xs, next] = bufs;
            k.held_tick(x, p, hl, h, d, xs, next, |st| seen(st))
        }
    }
}

/// The full-pose laws in the lock-step engine: their lane kernels (every law in `f64` and `f32`,
/// each lane the bits of its run alone) and the runs' scalar laws (initial states, guards).
pub(crate) struct PoseLaw<S: Lane> {
    laws: Vec<PoseAny<Elem<S>>>,
    kernel: PoseKernel<S>,
}

impl<S: Lane> EngineLaw<S> for PoseLaw<S> {
    type K = PoseKernel<S>;
    type Before = ();

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws: Vec<PoseAny<Elem<S>>> = sims
            .iter()
            .map(|s| match PoseAny::of(&s.controller) {
                Some(Ok(l)) => Ok(l),
                Some(Err(_)) => Err("the controller parameters do not fit the precision"),
                None => Err("runs differ in controller.kind"),
            })
            .collect::<Result<_, _>>()?;
        if laws.iter().any(|l| !l.same_law(&laws[0])) {
            return Err("runs differ in controller.kind");
        }
        if laws.len() > S::LANES {
            return Err("a batch takes from one run up to its lane count");
        }
        Ok(Self {
            kernel: PoseKernel::gather(&laws)?,
            laws,
        })
    }
    fn kernel(&self) -> &PoseKernel<S> {
        &self.kernel
    }
    fn runner_guards(&self, l: usize) -> RunnerGuards {
        at(&self.laws, l).runner_guards()
    }
    fn zeros() -> PoseState<Elem<S>> {
        PoseState::None
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, Elem<S>>,
    ) -> Result<PoseState<Elem<S>>, ControlError> {
        at(&self.laws, l).initial_state(i)
    }
    fn gather_state(x: &[PoseState<Elem<S>>; MAX_LANES]) -> PoseLaneState<S> {
        // A lane whose law rejected its start holds the placeholder: it takes a started lane's
        // state (it is neither advanced nor reported).
        let started = x
            .iter()
            .take(S::LANES)
            .find(|s| !matches!(s, PoseState::None));
        let Some(first) = started else {
            return PoseLaneState::None;
        };
        let x: [PoseState<Elem<S>>; MAX_LANES] = core::array::from_fn(|l| match x[l] {
            PoseState::None => *first,
            s => s,
        });
        gather_state::<S, PoseLaneState<S>>(&x[..S::LANES])
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        _: &FullReference<Elem<S>>,
        flat: &FlatSample<Elem<S>>,
    ) -> (PoseLanePrepared<S>, Mask<S>) {
        let input = PoseLaneInput {
            m: plant.measured(meas),
            flat: flat.map(S::splat),
        };
        self.kernel.prepare(&input)
    }
    fn before(_: &PoseLaneState<S>) {}
    #[inline(always)]
    fn diag_view(_: &(), d: &PoseLaneDiag<S>, l: usize) -> CommonDiag {
        d.lane(l)
    }
    #[inline(always)]
    fn hold_view(h: &PoseLaneHold<S>, l: usize) -> [f64; 4] {
        h.lane(l)
    }
    #[inline(always)]
    fn e0(d: &PoseLaneDiag<S>, l: usize) -> f64 {
        d.e0(l)
    }
    fn any_state(x: &PoseState<Elem<S>>) -> AnyState {
        x.any()
    }
}
