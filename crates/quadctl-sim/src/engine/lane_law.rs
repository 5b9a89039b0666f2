//! The laws the lock-step engine ([`crate::batch`]) flies: each law's lane kernel
//! ([`LaneLaw`], the code its scalar controller runs at width 1) with what the engine needs
//! around it — the runs' own scalar laws (initial state, runner guards), the kernel's input from
//! the lanes' measurement and state, and what a run's observer is shown. One impl per law; the
//! engine's loop is written once over [`BatchLaw`].

use nalgebra::SVector;
use nalgebra::Vector3;
use quadctl_core::baseline::geometric::{GeometricParams, GeometricSo3};
use quadctl_core::baseline::pd::{PdFullState, PdParams};
use quadctl_core::baseline::px4::{Px4Cascade, Px4Diag};
use quadctl_core::baseline::rise::{RiseFullState, RiseHold, RiseParams, RisePrepared, RiseState};
use quadctl_core::baseline::se3::{FullPoseMeasurement, LeeSe3, Se3Diag, Se3Input};
use quadctl_core::baseline::{BaselineDiag, FullReference, FullStateInput, FullStateMeasurement};
use quadctl_core::batch::{Lanes, MAX_LANES, OfbBatch, PerLaneLaw};
use quadctl_core::controller::{Eval, HeldTick};
use quadctl_core::ode::{OdeState, Stateless};
use quadctl_core::ofb::params::NN_HIDDEN;
use quadctl_core::ofb::{
    OfbDiag, OfbInput, OfbState, OutputMeasurement, SwitchHold, TrackingReference, Xian2015Ofb,
    Xian2015Params,
};
use quadctl_core::position::{
    AttitudeLaw, FlatSample, OfbPositionState, PositionInput, PositionLoop,
};
use quadctl_core::scalar::Real;
use quadctl_core::scalar::{Lane, Mask, gather, lane, to_f64, v3};
use quadctl_core::{ControlError, Controller, LaneLaw, PerLane, Quat, RunnerGuards};

use crate::Simulation;
use crate::law::{AnyLaw, AnyState, CommonDiag, PoseDiag};
use crate::plant::PlantState;

/// The element type of a lane scalar.
pub(crate) type E<S> = <S as nalgebra::SimdValue>::Element;

/// A law's per-lane state at the scalar type.
pub(crate) type ScalarState<S, L> =
    <<<L as BatchLaw<S>>::K as LaneLaw<S>>::State as PerLane<S>>::Scalar;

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
pub(crate) trait BatchLaw<S: Lane>: Sized {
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
        input: &LaneInput<'_, E<S>>,
    ) -> Result<ScalarState<S, Self>, ControlError>;
    /// Lane `l` of the result is `x[l]`.
    fn gather_state(x: &[ScalarState<S, Self>; MAX_LANES]) -> <Self::K as LaneLaw<S>>::State;
    /// The kernel's input and prepared terms for all lanes.
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        reference: &FullReference<E<S>>,
        flat: &FlatSample<E<S>>,
    ) -> (<Self::K as LaneLaw<S>>::Prepared, Mask<S>);
    /// [`BatchLaw::prepare`] at step `k` of the run (a law may reuse what another batch on this
    /// thread computed at the same step from the same shared values).
    #[inline(always)]
    fn prepare_at(
        &self,
        _k: u64,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        reference: &FullReference<E<S>>,
        flat: &FlatSample<E<S>>,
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
    r: &FullReference<E<S>>,
) -> FullStateInput<S> {
    FullStateInput {
        meas: FullStateMeasurement {
            q: m.q,
            omega_rad_s: x.omega_rad_s,
            z_m: m.z_m,
            zdot_m_s: x.zdot_m_s,
        },
        reference: r.map(S::splat),
    }
}

fn full_input_scalar<T: Copy + nalgebra::Scalar>(i: &LaneInput<'_, T>) -> FullStateInput<T> {
    FullStateInput {
        meas: FullStateMeasurement {
            q: i.meas.q,
            omega_rad_s: i.plant.omega_rad_s,
            z_m: i.meas.z_m,
            zdot_m_s: i.plant.zdot_m_s,
        },
        reference: *i.reference,
    }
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

/// Each run's law in the batch's precision (validated again: a gain may not fit `f32`).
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

/// The paper's output-feedback law (the NN hidden layer shared by the lanes, [`OfbBatch`]).
pub(crate) struct OfbLaw<S: Lane> {
    laws: Vec<Xian2015Ofb<E<S>>>,
    batch: OfbBatch<S>,
}

impl<S: Lane> BatchLaw<S> for OfbLaw<S> {
    type K = Xian2015Params<S>;
    type Before = (Vector3<S>, S);

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws = laws(sims, |c| match c {
            AnyLaw::Xian2015Ofb(c) => Some(Xian2015Ofb::new(c.params().cast())),
            _ => None,
        })?;
        let batch = OfbBatch::new(&laws).map_err(|e| e.field())?;
        Ok(Self { laws, batch })
    }
    fn kernel(&self) -> &Xian2015Params<S> {
        self.batch.params()
    }
    fn runner_guards(&self, l: usize) -> RunnerGuards {
        at(&self.laws, l).runner_guards()
    }
    fn zeros() -> OfbState<E<S>> {
        OfbState::zeros()
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, E<S>>,
    ) -> Result<OfbState<E<S>>, ControlError> {
        let input = OfbInput {
            meas: i.meas,
            reference: i.reference.tracking(),
        };
        at(&self.laws, l).initial_state(&input)
    }
    fn gather_state(x: &[OfbState<E<S>>; MAX_LANES]) -> OfbState<S> {
        // Lane l of every component is lane l's: zip lane 0 with itself, then fill the lanes.
        let mut o = x[0].map(S::splat);
        for (l, xl) in x.iter().enumerate().take(S::LANES).skip(1) {
            o = o.zip_map(&xl.map(S::splat), |a, b| {
                let mut a = a;
                a.replace(l, b.extract(l));
                a
            });
        }
        o
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        _: &PlantState<S>,
        r: &FullReference<E<S>>,
        _: &FlatSample<E<S>>,
    ) -> (quadctl_core::ofb::OfbPrepared<S>, Mask<S>) {
        self.batch.prepare(meas, &r.tracking())
    }
    #[inline(always)]
    fn prepare_at(
        &self,
        k: u64,
        meas: &OutputMeasurement<S>,
        _: &PlantState<S>,
        r: &FullReference<E<S>>,
        _: &FlatSample<E<S>>,
    ) -> (quadctl_core::ofb::OfbPrepared<S>, Mask<S>) {
        if S::LANES == 1 {
            // A run alone computes σ itself: the memo pays off only when the batches of a
            // campaign share it (and writing it costs a run alone about 10 % of its time).
            return self.batch.prepare(meas, &r.tracking());
        }
        let r = r.tracking();
        let key = sigma_key(&r);
        let known = SIGMA.with(|m| {
            let m = m.borrow();
            match m.at.get(k as usize) {
                Some(Some((kk, s))) if *kk == key => Some(*s),
                _ => None,
            }
        });
        let sigma = match known {
            Some(s) => SVector::from_fn(|i, _| nalgebra::convert::<f64, E<S>>(s[i])),
            None => {
                let s = self.batch.hidden(&r);
                if k < SIGMA_MAX_STEPS {
                    SIGMA.with(|m| {
                        let mut m = m.borrow_mut();
                        let k = k as usize;
                        if m.at.len() <= k {
                            m.at.resize(k + 1, None);
                        }
                        m.at[k] = Some((key, core::array::from_fn(|i| to_f64(s[i]))));
                    });
                }
                s
            }
        };
        self.batch.prepare_sigma(meas, &r, &sigma)
    }
    fn begin(&self) {
        if S::LANES == 1 {
            return;
        }
        // The memo holds σ for one (V̄, nn_enabled, precision): another one starts it afresh.
        let p = self.batch.shared();
        let mut key: Vec<u64> = p.vbar.iter().map(|v| to_f64(*v).to_bits()).collect();
        key.push(u64::from(p.nn_enabled));
        key.push(core::mem::size_of::<E<S>>() as u64);
        SIGMA.with(|m| {
            let mut m = m.borrow_mut();
            if m.key != key {
                m.key = key;
                m.at.clear();
            }
        });
    }
    fn before(x: &OfbState<S>) -> (Vector3<S>, S) {
        (x.e_f, x.e_fz)
    }
    fn any_state(state: &OfbState<E<S>>) -> AnyState {
        AnyState::Ofb(state.map(to_f64))
    }
    #[inline(always)]
    fn write_state(x: &OfbState<S>, l: usize, out: &mut AnyState) {
        let AnyState::Ofb(o) = out else {
            return *out = Self::any_state(&x.lane(l));
        };
        let f = |v: S| to_f64(lane(v, l));
        // Slices, not nalgebra's strided matrix iterators (which do not unroll here and made
        // this copy a fifth of the lock-step loop).
        #[inline(always)]
        fn put<S: Lane>(o: &mut [f64], x: &[S], f: impl Fn(S) -> f64) {
            for (o, x) in o.iter_mut().zip(x) {
                *o = f(*x);
            }
        }
        put(o.e_f.as_mut_slice(), x.e_f.as_slice(), f);
        put(o.p.as_mut_slice(), x.p.as_slice(), f);
        put(o.xi2.as_mut_slice(), x.xi2.as_slice(), f);
        put(o.w_hat.as_mut_slice(), x.w_hat.as_slice(), f);
        (o.e_fz, o.p_z) = (f(x.e_fz), f(x.p_z));
    }
    #[inline(always)]
    fn diag_view(before: &(Vector3<S>, S), d: &OfbDiag<S>, l: usize) -> CommonDiag {
        let f = |x: S| to_f64(lane(x, l));
        let v = |x: &Vector3<S>| v3(|i| f(x[i]));
        // `CommonDiag::ofb` of lane l's diagnostics, field by field.
        CommonDiag {
            e_q: Quat {
                w: f(d.e_q.w),
                v: v(&d.e_q.v),
            },
            e_z_m: f(d.e_z_m),
            n_hat: v(&d.n_hat),
            u_eq_n: f(d.u_eq_n),
            tilt: f(d.tilt),
            e_f: v(&before.0),
            r_f: v(&d.r_f),
            e_fz: f(before.1),
            r_fz: f(d.r_fz),
            pose: None,
        }
    }
    #[inline(always)]
    fn hold_view(hold: &SwitchHold<S>, l: usize) -> [f64; 4] {
        hold4(&hold.attitude, hold.altitude, |x| to_f64(lane(x, l)))
    }
    #[inline(always)]
    fn e0(d: &OfbDiag<S>, l: usize) -> f64 {
        to_f64(lane(d.e_q.w, l))
    }
}

/// The bits of what σ(V̄ᵀχ) of (37) reads of the reference: `q_d`, `ω_d`, `ω̇_d`.
#[inline(always)]
fn sigma_key<T: quadctl_core::Real>(r: &TrackingReference<T>) -> [u64; 10] {
    let b = |x: T| to_f64(x).to_bits();
    let (q, w, wd) = (&r.q_d, &r.omega_d_rad_s, &r.omega_d_dot_rad_s2);
    [
        b(q.w),
        b(q.v.x),
        b(q.v.y),
        b(q.v.z),
        b(w.x),
        b(w.y),
        b(w.z),
        b(wd.x),
        b(wd.y),
        b(wd.z),
    ]
}

/// σ(V̄ᵀχ) of (37) per step of the runs flown on this thread, with the bits of the reference it
/// was computed at: the batches of a campaign share the reference (and its `q_d` integrated in
/// the same precision, so the same bits), so σ is computed once per step per thread instead of
/// once per batch. A step whose reference bits differ computes it (and replaces the entry); the
/// memo is for one `V̄`, `nn_enabled` and precision at a time ([`BatchLaw::begin`]).
#[derive(Default)]
struct SigmaMemo {
    key: Vec<u64>,
    #[allow(clippy::type_complexity)]
    at: Vec<Option<([u64; 10], [f64; NN_HIDDEN])>>,
}

/// The longest horizon (steps) the σ memo covers (about 16 MB).
const SIGMA_MAX_STEPS: u64 = 100_000;

thread_local! {
    static SIGMA: core::cell::RefCell<SigmaMemo> = core::cell::RefCell::new(SigmaMemo::default());
}

/// A stateless full-state baseline (PD, SO(3)).
pub(crate) struct StatelessBaseline<S: Lane, P, C> {
    laws: Vec<C>,
    kernel: P,
    _s: core::marker::PhantomData<S>,
}

macro_rules! stateless_batch_law {
    ($params:ident, $law:ident, $variant:ident) => {
        impl<S: Lane> BatchLaw<S> for StatelessBaseline<S, $params<S>, $law<E<S>>> {
            type K = $params<S>;
            type Before = ();

            fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
                let laws = laws(sims, |c| match c {
                    AnyLaw::$variant(c) => Some($law::new(c.params().cast())),
                    _ => None,
                })?;
                let p: Vec<$params<E<S>>> = laws.iter().map(|c| *c.params()).collect();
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
                i: &LaneInput<'_, E<S>>,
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
                r: &FullReference<E<S>>,
                _: &FlatSample<E<S>>,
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
    laws: Vec<RiseFullState<E<S>>>,
    kernel: RiseParams<S>,
}

impl<S: Lane> BatchLaw<S> for RiseLaw<S> {
    type K = RiseParams<S>;
    type Before = ();

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws = laws(sims, |c| match c {
            AnyLaw::RiseFullState(c) => Some(RiseFullState::new(c.params().cast())),
            _ => None,
        })?;
        let p: Vec<RiseParams<E<S>>> = laws.iter().map(|c| *c.params()).collect();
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
    fn zeros() -> RiseState<E<S>> {
        RiseState::zeros()
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, E<S>>,
    ) -> Result<RiseState<E<S>>, ControlError> {
        at(&self.laws, l).initial_state(&full_input_scalar(i))
    }
    fn gather_state(x: &[RiseState<E<S>>; MAX_LANES]) -> RiseState<S> {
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
        r: &FullReference<E<S>>,
        _: &FlatSample<E<S>>,
    ) -> (RisePrepared<S>, Mask<S>) {
        self.kernel.prepare(&full_input(meas, plant, r))
    }
    fn before(_: &RiseState<S>) {}
    fn any_state(state: &RiseState<E<S>>) -> AnyState {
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

/// An attitude law inside the position loop, as the engine feeds and shows it.
pub(crate) trait PoseAttitude<T: Real>: AttitudeLaw<T> + Copy + 'static {
    /// What it senses of lane's measurement (`q`, `z`) and true state (ω, ż for a full-state
    /// law).
    fn sensed(meas: &OutputMeasurement<T>, plant: &PlantState<T>) -> Self::Sensed;
    /// `e_q`, `cos θ cos φ`, `n̂` and `r_f` of its diagnostics.
    fn view(d: &Self::Diag) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>);
    /// Its held attitude terms.
    fn hold_view(h: &Self::Hold) -> [f64; 3];
}

impl<T: Real> PoseAttitude<T> for Xian2015Ofb<T> {
    fn sensed(m: &OutputMeasurement<T>, _: &PlantState<T>) -> OutputMeasurement<T> {
        *m
    }
    fn view(d: &OfbDiag<T>) -> (Quat<f64>, f64, Vector3<f64>, Vector3<f64>) {
        let v = |x: &Vector3<T>| x.map(to_f64);
        (d.e_q.map(to_f64), to_f64(d.tilt), v(&d.n_hat), v(&d.r_f))
    }
    fn hold_view(h: &SwitchHold<T>) -> [f64; 3] {
        h.attitude.map(to_f64).into()
    }
}

macro_rules! full_state_pose_attitude {
    ($law:ident, $hold:ty, $hv:expr) => {
        impl<T: Real> PoseAttitude<T> for $law<T> {
            fn sensed(m: &OutputMeasurement<T>, p: &PlantState<T>) -> FullStateMeasurement<T> {
                FullStateMeasurement {
                    q: m.q,
                    omega_rad_s: p.omega_rad_s,
                    z_m: m.z_m,
                    zdot_m_s: p.zdot_m_s,
                }
            }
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
full_state_pose_attitude!(PdFullState, (), |_| [0.0; 3]);
full_state_pose_attitude!(GeometricSo3, (), |_| [0.0; 3]);
full_state_pose_attitude!(RiseFullState, RiseHold<T>, |h: &RiseHold<T>| h
    .attitude
    .map(to_f64)
    .into());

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

/// The position measured: horizontal position of the true state, the (sensor's) altitude.
fn position<T: Real>(m: &OutputMeasurement<T>, p: &PlantState<T>) -> Vector3<T> {
    Vector3::new(p.xy_m[0], p.xy_m[1], m.z_m)
}

fn pose_common(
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
        PositionInput {
            p_m: position(m, p),
            sensed: A::sensed(m, p),
            reference: *flat,
        }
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

/// The full-pose measurement of a lane: `q`, true ω, position (measured altitude), true velocity.
fn full_pose<T: Real>(
    m: &OutputMeasurement<T>,
    p: &PlantState<T>,
    f: &FlatSample<T>,
) -> Se3Input<T> {
    Se3Input {
        meas: FullPoseMeasurement {
            q: m.q,
            omega_rad_s: p.omega_rad_s,
            p_m: position(m, p),
            v_m_s: Vector3::new(p.xy_dot_m_s[0], p.xy_dot_m_s[1], p.zdot_m_s),
        },
        reference: *f,
    }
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
fn pose_mismatch() -> ControlError {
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

pose_any!(
    Ofb(PositionLoop<T, Xian2015Ofb<T>>),
    Pd(PositionLoop<T, PdFullState<T>>),
    Geometric(PositionLoop<T, GeometricSo3<T>>),
    Rise(PositionLoop<T, RiseFullState<T>>),
    Se3(LeeSe3<T>),
    Px4(Px4Cascade<T>),
);

impl<T: Real> PoseAny<T> {
    /// Held terms of another lane's law never reach [`Controller::hold`]; if they did, the
    /// evaluation would report the mismatch. A placeholder of the SE(3) law's (which has none).
    fn any_hold(&self) -> PoseHold<T> {
        PoseHold::Se3(())
    }
}

impl PoseAny<f64> {
    /// The full-pose law of a run, if it flies one.
    pub(crate) fn of(law: &AnyLaw) -> Option<Self> {
        Some(match *law {
            AnyLaw::PositionOfb(c) => PoseAny::Ofb(c),
            AnyLaw::PositionPd(c) => PoseAny::Pd(c),
            AnyLaw::PositionGeometric(c) => PoseAny::Geometric(c),
            AnyLaw::PositionRise(c) => PoseAny::Rise(c),
            AnyLaw::LeeSe3(c) => PoseAny::Se3(c),
            AnyLaw::Px4Cascade(c) => PoseAny::Px4(c),
            _ => return None,
        })
    }
}

/// The full-pose laws in the lock-step engine: each run's scalar controller in its lane
/// ([`PerLaneLaw`]: the same bits as the run alone), in `f64` (their gains have no `f32` form
/// yet).
pub(crate) struct PoseLaw<S: Lane> {
    kernel: PerLaneLaw<PoseAny<E<S>>>,
}

impl<S: Lane> BatchLaw<S> for PoseLaw<S> {
    type K = PerLaneLaw<PoseAny<E<S>>>;
    type Before = ();

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws: Option<Vec<PoseAny<E<S>>>> = sims
            .iter()
            .map(|s| {
                let law = PoseAny::of(&s.controller)?;
                (&law as &dyn core::any::Any)
                    .downcast_ref::<PoseAny<E<S>>>()
                    .copied()
            })
            .collect();
        let laws = laws.ok_or(match core::mem::size_of::<E<S>>() {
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
    fn zeros() -> PoseState<E<S>> {
        PoseState::Se3(Stateless)
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, E<S>>,
    ) -> Result<PoseState<E<S>>, ControlError> {
        self.kernel.law(l).initial_state(&PoseInput {
            meas: i.meas,
            plant: *i.plant,
            flat: *i.flat,
        })
    }
    fn gather_state(x: &[PoseState<E<S>>; MAX_LANES]) -> Lanes<PoseState<E<S>>> {
        Lanes(*x)
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        plant: &PlantState<S>,
        _: &FullReference<E<S>>,
        flat: &FlatSample<E<S>>,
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
    fn before(_: &Lanes<PoseState<E<S>>>) {}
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
    fn hold_view(h: &Lanes<Option<PoseHold<E<S>>>>, l: usize) -> [f64; 4] {
        h.0[l].as_ref().map_or([0.0; 4], PoseHold::view)
    }
    fn e0(d: &Lanes<Result<CommonDiag, ControlError>>, l: usize) -> f64 {
        d.0[l].as_ref().map_or(1.0, |d| d.e_q.w)
    }
    fn any_state(x: &PoseState<E<S>>) -> AnyState {
        x.any()
    }
}
