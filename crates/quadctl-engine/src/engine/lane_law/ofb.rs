//! The paper's output-feedback law (attitude (29), (36)–(39), (23); altitude (70), (79), (67)) on
//! lanes: its kernel, its scalar laws per run, and σ(V̄ᵀχ) of (37) once per step per thread.

use super::*;

/// The paper's output-feedback law (the NN hidden layer shared by the lanes, [`OfbBatch`]).
pub(crate) struct OfbLaw<S: Lane> {
    pub(crate) laws: Vec<Xian2015Ofb<Elem<S>>>,
    pub(crate) batch: OfbBatch<S>,
}

impl<S: Lane> EngineLaw<S> for OfbLaw<S> {
    type K = Xian2015Params<S>;
    type Before = (Vector3<S>, S);

    fn new(sims: &[Simulation]) -> Result<Self, &'static str> {
        let laws = laws(sims, |c| match c {
            AnyLaw::Xian2015Ofb(c) => Some(in_precision(c, || Xian2015Ofb::new(c.params().cast()))),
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
    fn zeros() -> OfbState<Elem<S>> {
        OfbState::zeros()
    }
    fn initial_state(
        &self,
        l: usize,
        i: &LaneInput<'_, Elem<S>>,
    ) -> Result<OfbState<Elem<S>>, ControlError> {
        let input = OfbInput {
            meas: i.meas,
            reference: i.reference.tracking(),
        };
        at(&self.laws, l).initial_state(&input)
    }
    fn gather_state(x: &[OfbState<Elem<S>>; MAX_LANES]) -> OfbState<S> {
        gather_state::<S, OfbState<S>>(&x[..S::LANES])
    }
    #[inline(always)]
    fn prepare(
        &self,
        meas: &OutputMeasurement<S>,
        _: &PlantState<S>,
        r: &FullReference<Elem<S>>,
        _: &FlatSample<Elem<S>>,
    ) -> (quadctl_core::ofb::OfbPrepared<S>, Mask<S>) {
        self.batch.prepare(meas, &r.tracking())
    }
    #[inline(always)]
    fn prepare_at(
        &self,
        k: u64,
        meas: &OutputMeasurement<S>,
        _: &PlantState<S>,
        r: &FullReference<Elem<S>>,
        _: &FlatSample<Elem<S>>,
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
            Some(s) => SVector::from_fn(|i, _| nalgebra::convert::<f64, Elem<S>>(s[i])),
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
        key.push(core::mem::size_of::<Elem<S>>() as u64);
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
    fn any_state(state: &OfbState<Elem<S>>) -> AnyState {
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
pub(super) fn sigma_key<T: quadctl_core::Real>(r: &TrackingReference<T>) -> [u64; 10] {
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
/// memo is for one `V̄`, `nn_enabled` and precision at a time ([`EngineLaw::begin`]).
#[derive(Default)]
pub(super) struct SigmaMemo {
    pub(crate) key: Vec<u64>,
    #[allow(clippy::type_complexity)]
    pub(crate) at: Vec<Option<([u64; 10], [f64; NN_HIDDEN])>>,
}

/// The longest horizon (steps) the σ memo covers (about 16 MB).
pub(super) const SIGMA_MAX_STEPS: u64 = 100_000;

thread_local! {
    static SIGMA: core::cell::RefCell<SigmaMemo> = core::cell::RefCell::new(SigmaMemo::default());
}
