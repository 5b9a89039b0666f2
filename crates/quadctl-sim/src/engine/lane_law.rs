//! The laws the lock-step engine ([`crate::batch`]) flies: each law's lane kernel
//! ([`LaneLaw`], the code its scalar controller runs at width 1) with what the engine needs
//! around it — the runs' own scalar laws (initial state, runner guards), the kernel's input from
//! the lanes' measurement and state, and what a run's observer is shown. One impl per law; the
//! engine's loop is written once over [`BatchLaw`].

use nalgebra::SVector;
use nalgebra::Vector3;
use quadctl_core::baseline::geometric::{GeometricParams, GeometricSo3};
use quadctl_core::baseline::pd::{PdFullState, PdParams};
use quadctl_core::baseline::rise::{RiseFullState, RiseHold, RiseParams, RisePrepared, RiseState};
use quadctl_core::baseline::{BaselineDiag, FullReference, FullStateInput, FullStateMeasurement};
use quadctl_core::batch::{MAX_LANES, OfbBatch};
use quadctl_core::ode::Stateless;
use quadctl_core::ofb::params::NN_HIDDEN;
use quadctl_core::ofb::{
    OfbDiag, OfbInput, OfbState, OutputMeasurement, SwitchHold, TrackingReference, Xian2015Ofb,
    Xian2015Params,
};
use quadctl_core::scalar::{Lane, Mask, gather, lane, to_f64, v3};
use quadctl_core::{ControlError, Controller, LaneLaw, PerLane, Quat, RunnerGuards};

use crate::Simulation;
use crate::law::{AnyLaw, AnyState, CommonDiag};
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
    ) -> (<Self::K as LaneLaw<S>>::Prepared, Mask<S>) {
        self.prepare(meas, plant, reference)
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
