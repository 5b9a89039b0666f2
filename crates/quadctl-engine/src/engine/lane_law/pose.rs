//! The full-pose laws (the position loop around an attitude law, Lee et al.'s SE(3), the PX4
//! cascade) on lanes: each run's scalar controller, stepped per lane.

use super::*;

/// An attitude law inside the position loop, as the engine feeds and shows it.
pub(crate) trait PoseAttitude<T: Real>: AttitudeLaw<T> + Copy + 'static {
    /// `e_q`, `cos θ cos φ`, `n̂` and `r_f` of its diagnostics.
    fn view(d: &Self::Diag) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>);
    /// Its held attitude terms.
    fn hold_view(h: &Self::Hold) -> [f64; 3];
}

impl<T: Real> PoseAttitude<T> for Xian2015Ofb<T> {
    fn view(d: &OfbDiag<T>) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>) {
        let v = |x: &Vector3<T>| x.map(to_f64);
        (d.e_q.map(to_f64), to_f64(d.tilt), v(&d.n_hat), v(&d.r_f))
    }
    fn hold_view(h: &SwitchHold<T>) -> [f64; 3] {
        h.attitude.map(to_f64).into()
    }
}

macro_rules! full_state_pose_attitude {
    ($($law:ident)::+, $hold:ty, $hv:expr) => {
        impl<T: Real> PoseAttitude<T> for $($law)::+<T> {
            fn view(d: &BaselineDiag<T>) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>) {
                (
                    d.e_q.map(to_f64),
                    to_f64(d.tilt),
                    Vector3::zeros(),
                    Vector3::zeros(),
                )
            }
            fn hold_view(h: &$hold) -> [f64; 3] {
                ($hv)(h)
            }
        }
    };
}
full_state_pose_attitude!(RiseFullState, RiseHold<T>, |h: &RiseHold<T>| h
    .attitude
    .map(to_f64)
    .into());

/// The position loop's [`PoseAttitude`] of each stateless law of the registry (no held terms),
/// and [`PoseAny`] of every full-pose law: the position loop around each attitude law, and each
/// full-pose law of the registry.
macro_rules! pose_laws {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $($rest:tt)*)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $($frest:tt)*)),*]
    ) => {
        $(pose_laws!(@ $class, $law);)*
        pose_any!(
            $($pv(PositionLoop<T, quadctl_core::registry::$law<T>>),)*
            $($fv(quadctl_core::registry::$flaw<T>)),*
        );

        impl PoseAny<f64> {
            /// The full-pose law of a run, if it flies one.
            pub(crate) fn of(law: &AnyLaw) -> Option<Self> {
                Some(match *law {
                    $(AnyLaw::$pv(c) => PoseAny::$pv(c),)*
                    $(AnyLaw::$fv(c) => PoseAny::$fv(c),)*
                    _ => return None,
                })
            }
        }
    };
    (@ stateless, $law:ident) => {
        full_state_pose_attitude!(quadctl_core::registry::$law, (), |_| [0.0; 3]);
    };
    (@ $class:ident, $law:ident) => {};
}

/// A full-pose law the engine flies per lane ([`PerLaneLaw`]).
pub(crate) trait PoseController<T: Real>: Controller<T> + Copy + 'static {
    /// Lane input from its measurement (`q`, `z`), its true state (the horizontal position;
    /// ω and the velocity for the laws that read them) and the flat reference.
    fn input(m: &OutputMeasurement<T>, p: &PlantState<T>, flat: &FlatSample<T>) -> Self::Input;
    /// The diagnostics as an observer's view shows them.
    /// The diagnostics as an observer's view shows them.
    fn view(d: &Self::Diag) -> CommonDiag;
    /// The held terms as a view shows them (attitude axes 1–3, altitude).
    fn hold_view(h: &Self::Hold) -> [f64; 4];
    /// The state as a view shows it.
    fn any_state(x: &Self::State) -> AnyState;
}

pub(super) fn pose_common(
    e_q: Quat<f64>,
    tilt: f64,
    n_hat: Vector3<f64>,
    r_f: Vector3<f64>,
    pose: PoseDiag,
) -> CommonDiag {
    CommonDiag {
        e_q,
        e_z_m: pose.e_m.z,
        n_hat,
        u_eq_n: pose.force_n.z,
        tilt,
        e_f: Vector3::zeros(),
        r_f,
        e_fz: 0.0,
        r_fz: 0.0,
        pose: Some(pose),
    }
}

impl<T: Real, A: PoseAttitude<T>> PoseController<T> for PositionLoop<T, A> {
    fn input(m: &OutputMeasurement<T>, p: &PlantState<T>, flat: &FlatSample<T>) -> Self::Input {
        PositionInput::new(&p.measured(m), *flat)
    }
    fn view(d: &Self::Diag) -> CommonDiag {
        let (e_q, tilt, n_hat, r_f) = A::view(&d.attitude);
        pose_common(
            e_q,
            tilt,
            n_hat,
            r_f,
            PoseDiag::new(&d.target, &d.force_n, &d.e_m),
        )
    }
    fn hold_view(h: &Self::Hold) -> [f64; 4] {
        let a = h.start.map_or([0.0; 3], |s| A::hold_view(&s.attitude_hold));
        [a[0], a[1], a[2], to_f64(h.position.z)]
    }
    fn any_state(x: &Self::State) -> AnyState {
        let p = &x.position;
        let v = |x: &Vector3<T>| x.map(to_f64);
        AnyState::Position(OfbPositionState {
            e_f: v(&p.e_f),
            p_f: v(&p.p_f),
            f_c: v(&p.f_c),
            f_c_dot: v(&p.f_c_dot),
        })
    }
}

/// The full-pose input of a lane: `q`, true ω, position (measured altitude), true velocity.
pub(super) fn full_pose<T: Real>(
    m: &OutputMeasurement<T>,
    p: &PlantState<T>,
    f: &FlatSample<T>,
) -> Se3Input<T> {
    Se3Input::new(&p.measured(m), *f)
}

impl<T: Real> PoseController<T> for LeeSe3<T> {
    fn input(m: &OutputMeasurement<T>, p: &PlantState<T>, f: &FlatSample<T>) -> Se3Input<T> {
        full_pose(m, p, f)
    }
    fn view(d: &Se3Diag<T>) -> CommonDiag {
        let pose = PoseDiag::new(&d.target, &d.force_n, &d.e_m);
        let (e_q, tilt) = (d.e_q.map(to_f64), to_f64(d.tilt));
        pose_common(e_q, tilt, Vector3::zeros(), Vector3::zeros(), pose)
    }
    fn hold_view(_: &()) -> [f64; 4] {
        [0.0; 4]
    }
    fn any_state(_: &Stateless) -> AnyState {
        AnyState::Stateless
    }
}

impl<T: Real> PoseController<T> for Px4Cascade<T> {
    fn input(m: &OutputMeasurement<T>, p: &PlantState<T>, f: &FlatSample<T>) -> Se3Input<T> {
        full_pose(m, p, f)
    }
    fn view(d: &Px4Diag<T>) -> CommonDiag {
        let pose = PoseDiag::new(&d.target, &d.force_n, &d.e_m);
        let (e_q, tilt) = (d.e_q.map(to_f64), to_f64(d.tilt));
        pose_common(e_q, tilt, Vector3::zeros(), Vector3::zeros(), pose)
    }
    fn hold_view(_: &Vector3<T>) -> [f64; 4] {
        [0.0; 4]
    }
    fn any_state(x: &Vector3<T>) -> AnyState {
        AnyState::Px4(x.map(to_f64))
    }
}

/// What a full-pose law is given of one lane at an instant: its measurement (`q`, `z`), its true
/// state (each law reads only what [`PoseController::input`] takes) and the flat reference.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PoseInput<T: Real> {
    pub meas: OutputMeasurement<T>,
    pub plant: PlantState<T>,
    pub flat: FlatSample<T>,
}

/// A state, held terms or prepared input of another law than the lane's (a programming error
/// of the engine, reported, never a panic).
pub(super) fn pose_mismatch() -> ControlError {
    ControlError::NonFinite {
        term: quadctl_core::Term::State,
    }
}

/// Every full-pose law as one controller type, so that the engine's loop is instantiated once
/// for them all (per lane type), not once per law.
macro_rules! pose_any {
    ($($v:ident($law:ty)),* $(,)?) => {
        /// A full-pose law (one of the position loops, SE(3), the PX4-style cascade).
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseAny<T: Real> { $($v($law)),* }

        /// The state of a [`PoseAny`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseState<T: Real> { $($v(<$law as Controller<T>>::State)),* }

        /// The held terms of a [`PoseAny`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PoseHold<T: Real> { $($v(<$law as Controller<T>>::Hold)),* }

        /// The prepared input of a [`PoseAny`].
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug)]
        pub(crate) enum PosePrepared<T: Real> { $($v(<$law as Controller<T>>::Prepared)),* }

        impl<T: Real> OdeState<T> for PoseState<T> {
            #[inline]
            fn add_scaled(&self, k: T, d: &Self) -> Self {
                match (self, d) {
                    $((PoseState::$v(a), PoseState::$v(b)) => PoseState::$v(a.add_scaled(k, b)),)*
                    #[allow(unreachable_patterns)]
                    _ => *self,
                }
            }
        }

        impl<T: Real> PoseState<T> {
            /// As an observer's view shows it.
            pub(crate) fn any(&self) -> AnyState {
                match self { $(PoseState::$v(x) => <$law as PoseController<T>>::any_state(x)),* }
            }
        }

        impl<T: Real> PoseHold<T> {
            /// As an observer's view shows them (attitude axes 1–3, altitude).
            pub(crate) fn view(&self) -> [f64; 4] {
                match self { $(PoseHold::$v(h) => <$law as PoseController<T>>::hold_view(h)),* }
            }
        }

        impl<T: Real> Controller<T> for PoseAny<T> {
            type Input = PoseInput<T>;
            type State = PoseState<T>;
            type Hold = PoseHold<T>;
            type Diag = CommonDiag;
            type Prepared = PosePrepared<T>;

            fn runner_guards(&self) -> RunnerGuards {
                match self { $(PoseAny::$v(c) => c.runner_guards()),* }
            }
            fn initial_state(&self, i: &PoseInput<T>) -> Result<PoseState<T>, ControlError> {
                Ok(match self {
                    $(PoseAny::$v(c) => PoseState::$v(
                        c.initial_state(&<$law as PoseController<T>>::input(&i.meas, &i.plant, &i.flat))?
                    )),*
                })
            }
            fn hold(&self, x: &PoseState<T>, pre: &PosePrepared<T>) -> PoseHold<T> {
                match (self, x, pre) {
                    $((PoseAny::$v(c), PoseState::$v(x), PosePrepared::$v(p)) => PoseHold::$v(c.hold(x, p)),)*
                    // Never reached (one law per lane); the evaluation reports the mismatch.
                    #[allow(unreachable_patterns)]
                    _ => self.any_hold(),
                }
            }
            fn prepare(&self, i: &PoseInput<T>) -> Result<PosePrepared<T>, ControlError> {
                Ok(match self {
                    $(PoseAny::$v(c) => PosePrepared::$v(
                        c.prepare(&<$law as PoseController<T>>::input(&i.meas, &i.plant, &i.flat))?
                    )),*
                })
            }
            fn eval_prepared(
                &self,
                x: &PoseState<T>,
                pre: &PosePrepared<T>,
                hold: &PoseHold<T>,
            ) -> Result<Eval<T, PoseState<T>, CommonDiag>, ControlError> {
                match (self, x, pre, hold) {
                    $((PoseAny::$v(c), PoseState::$v(x), PosePrepared::$v(p), PoseHold::$v(h)) => {
                        let e = c.eval_prepared(x, p, h)?;
                        Ok(Eval {
                            command: e.command,
                            derivative: PoseState::$v(e.derivative),
                            diag: <$law as PoseController<T>>::view(&e.diag),
                        })
                    })*
                    #[allow(unreachable_patterns)]
                    _ => Err(pose_mismatch()),
                }
            }
            fn held_tick(
                &self,
                x: &PoseState<T>,
                pre: &PosePrepared<T>,
                hold: &PoseHold<T>,
                h: T,
            ) -> Result<HeldTick<T, CommonDiag, PoseState<T>>, ControlError> {
                match (self, x, pre, hold) {
                    $((PoseAny::$v(c), PoseState::$v(x), PosePrepared::$v(p), PoseHold::$v(hl)) => {
                        let t = c.held_tick(x, p, hl, h)?;
                        Ok(HeldTick {
                            command: t.command,
                            diag: <$law as PoseController<T>>::view(&t.diag),
                            next: PoseState::$v(t.next),
                        })
                    })*
                    #[allow(unreachable_patterns)]
                    _ => Err(pose_mismatch()),
                }
            }
        }
    };
}

quadctl_core::for_each_law!(pose_laws!);

impl<T: Real> PoseAny<T> {
    /// Held terms of another lane's law never reach [`Controller::hold`]; if they did, the
    /// evaluation would report the mismatch. A placeholder of the SE(3) law's (which has none).
    fn any_hold(&self) -> PoseHold<T> {
        PoseHold::LeeSe3(())
    }
}

/// The full-pose laws in the lock-step engine: each run's scalar controller in its lane
/// ([`PerLaneLaw`]: the same bits as the run alone), in `f64` (their gains have no `f32` form
/// yet).
pub(crate) struct PoseLaw<S: Lane> {
    pub(crate) kernel: PerLaneLaw<PoseAny<Elem<S>>>,
}

impl<S: Lane> EngineLaw<S> for PoseLaw<S> {
    type K = PerLaneLaw<PoseAny<Elem<S>>>;
    type Before = ();

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws: Option<Vec<PoseAny<Elem<S>>>> = sims
            .iter()
            .map(|s| {
                let law = PoseAny::of(&s.controller)?;
                (&law as &dyn core::any::Any)
                    .downcast_ref::<PoseAny<Elem<S>>>()
                    .copied()
            })
            .collect();
        let laws = laws.ok_or(match core::mem::size_of::<Elem<S>>() {
            8 => "runs differ in controller.kind",
            _ => "the full-pose laws (a position trajectory) fly in f64 only",
        })?;
        let k0 = core::mem::discriminant(&laws[0]);
        if laws.iter().any(|l| core::mem::discriminant(l) != k0) {
            return Err("runs differ in controller.kind");
        }
        Ok(Self {
            kernel: PerLaneLaw::new(&laws)
                .ok_or("a batch takes from one run up to its lane count")?,
        })
    }
    fn kernel(&self) -> &Self::K {
        &self.kernel
    }
    fn runner_guards(&self, l: usize) -> RunnerGuards {
        self.kernel.law(l).runner_guards()
    }
    fn zeros() -> PoseState<Elem<S>> {
        PoseState::LeeSe3(Stateless)
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, Elem<S>>,
    ) -> Result<PoseState<Elem<S>>, ControlError> {
        self.kernel.law(l).initial_state(&PoseInput {
            meas: i.meas,
            plant: *i.plant,
            flat: *i.flat,
        })
    }
    fn gather_state(x: &[PoseState<Elem<S>>; MAX_LANES]) -> Lanes<PoseState<Elem<S>>> {
        Lanes(*x)
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        _: &FullReference<Elem<S>>,
        flat: &FlatSample<Elem<S>>,
    ) -> (<Self::K as LaneLaw<S>>::Prepared, Mask<S>) {
        let mut input = Lanes(
            [PoseInput {
                meas: OutputMeasurement {
                    q: meas.q.map(|x| lane(x, 0)),
                    z_m: lane(meas.z_m, 0),
                },
                plant: plant.lane(0),
                flat: *flat,
            }; MAX_LANES],
        );
        for l in 1..S::LANES {
            input.0[l].meas = OutputMeasurement {
                q: meas.q.map(|x| lane(x, l)),
                z_m: lane(meas.z_m, l),
            };
            input.0[l].plant = plant.lane(l);
        }
        LaneLaw::<S>::prepare(&self.kernel, &input)
    }
    fn before(_: &Lanes<PoseState<Elem<S>>>) {}
    fn diag_view(_: &(), d: &Lanes<Result<CommonDiag, ControlError>>, l: usize) -> CommonDiag {
        match &d.0[l] {
            Ok(d) => *d,
            // A failed lane stops at this evaluation; its view is not shown again.
            Err(_) => CommonDiag::baseline(&BaselineDiag {
                e_q: Quat::identity(),
                e_z_m: 0.0,
                u_eq_n: 0.0,
                tilt: 1.0,
            }),
        }
    }
    fn hold_view(h: &Lanes<Option<PoseHold<Elem<S>>>>, l: usize) -> [f64; 4] {
        h.0[l].as_ref().map_or([0.0; 4], PoseHold::view)
    }
    fn e0(d: &Lanes<Result<CommonDiag, ControlError>>, l: usize) -> f64 {
        d.0[l].as_ref().map_or(1.0, |d| d.e_q.w)
    }
    fn any_state(x: &PoseState<Elem<S>>) -> AnyState {
        x.any()
    }
}
