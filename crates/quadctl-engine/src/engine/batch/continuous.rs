//! The paper's continuous-time loop in lock step: the law inside the joint RK4 of every lane
//! (plant, `q_d`, the law's state and the motors), as one run is integrated (errata,
//! "How to integrate"). At the start of each step every lane draws its sensor noise (held over
//! the step's stages) and its law is prepared and evaluated, its `sgn(·)` terms held; at each of
//! the three later stages the law is prepared again on that stage's measurement and reference
//! and evaluated with the held terms. A lane whose law fails at a stage stops at that stage's
//! time, as the run alone does; the other lanes go on.

use super::*;
use quadctl_core::ode::rk4_step_in_place;

/// What the continuous lock-step RK4 integrates: the world (plant per lane, shared `q_d`,
/// motors) and the law's state per lane. [`JointState`], lane-wise.
#[derive(Clone, Copy)]
pub(super) struct JointLanes<S: Lane, X> {
    w: World<S>,
    /// The law's state per lane.
    pub(super) c: X,
}

impl<S: Lane, X: OdeState<S>> OdeState<S> for JointLanes<S, X> {
    #[inline(always)]
    fn add_scaled(&self, k: S, d: &Self) -> Self {
        Self {
            w: self.w.add_scaled(k, &d.w),
            c: self.c.add_scaled(k, &d.c),
        }
    }

    /// In place, with [`add_scaled`](OdeState::add_scaled)'s arithmetic (a law's state in
    /// lanes is over a kilobyte).
    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: S, d: &Self) {
        self.w = x.w.add_scaled(k, &d.w);
        self.c.set_scaled(&x.c, k, &d.c);
    }

    #[inline(always)]
    fn axpy(&mut self, k: S, d: &Self) {
        self.w = self.w.add_scaled(k, &d.w);
        self.c.axpy(k, &d.c);
    }
}

/// The joint state of a continuous lock-step run (boxed: over a kilobyte of lanes) with the
/// stages' derivative and argument and the next state (every component written before it is
/// read).
pub(super) struct Joint<S: Lane, X> {
    /// The state at the current step.
    pub(super) x: Box<JointLanes<S, X>>,
    d: Box<JointLanes<S, X>>,
    xs: Box<JointLanes<S, X>>,
    next: Box<JointLanes<S, X>>,
}

/// A lane's first failed check in a step: the time of the stage and the error.
type StageFail = Option<(f64, quadctl_core::ControlError)>;

/// The joint state of law `L`'s lanes.
type JointOf<S, L> = JointLanes<S, <<L as EngineLaw<S>>::K as LaneLaw<S>>::State>;

impl<S: Lane, L: EngineLaw<S>> Lockstep<'_, S, L> {
    /// The joint state at the start of a continuous run, with its stages' buffers.
    pub(super) fn joint(&self) -> Joint<S, <L::K as LaneLaw<S>>::State> {
        let x = Box::new(JointLanes {
            w: World {
                plant: self.base.x,
                q_d: self.base.q_d,
                motors: self.base.motors,
            },
            c: *self.xc,
        });
        Joint {
            d: x.clone(),
            xs: x.clone(),
            next: x.clone(),
            x,
        }
    }

    /// The law at the start of continuous step `k` ([`Lockstep::start_step`] on the joint
    /// state; `keep_details` as for [`Lockstep::take`]); returns the held terms.
    #[inline(always)]
    pub(super) fn continuous_start<const AVX2: bool>(
        &mut self,
        k: u64,
        t: f64,
        ex: &Exo<S>,
        j: &mut Joint<S, <L::K as LaneLaw<S>>::State>,
        keep_details: bool,
    ) -> <L::K as LaneLaw<S>>::Hold {
        self.start_step::<AVX2>(k, t, ex, &mut j.x, &mut j.d.c, keep_details)
    }

    /// RK4 over continuous step `k` ([`Lockstep::advance_joint`]), the joint state moved on
    /// and the lanes' plant, `q_d` and motors with it; returns the signals at `t + h`.
    #[inline(always)]
    pub(super) fn continuous_advance<const AVX2: bool>(
        &mut self,
        k: u64,
        ex0: &Exo<S>,
        hold: &<L::K as LaneLaw<S>>::Hold,
        j: &mut Joint<S, <L::K as LaneLaw<S>>::State>,
    ) -> Exo<S> {
        let ex1 =
            self.advance_joint::<AVX2>(k, ex0, hold, &j.x, (&mut j.d, &mut j.xs), &mut j.next);
        core::mem::swap(&mut j.x, &mut j.next);
        (self.base.x, self.base.q_d, self.base.motors) = (j.x.w.plant, j.x.w.q_d, j.x.w.motors);
        ex1
    }

    /// Lane `l`'s measurement of plant state `x` with its held noise draw
    /// (`Sensors::corrupt`): the true state for ideal sensors and padding lanes.
    #[inline(always)]
    fn lane_measurement(&self, x: &PlantState<S>, l: usize) -> OutputMeasurement<f64> {
        let p = x.lane(l.min(S::LANES - 1)).map(to_f64);
        match self.base.sensors.get(l) {
            Some(sn) if !self.base.ideal_sensors[l] => sn.corrupt(&p.q, p.z_m, &self.base.noise[l]),
            _ => exact(&p),
        }
    }

    /// Each lane's measurement of `x` ([`Lockstep::lane_measurement`]; lanes past `S::LANES`
    /// are left the identity), when any run's sensors are not ideal.
    #[inline(always)]
    fn lane_measurements(&self, x: &PlantState<S>) -> Option<[OutputMeasurement<f64>; MAX_LANES]> {
        if self.base.ideal_sensors.iter().all(|i| *i) {
            return None;
        }
        let mut m = [OutputMeasurement {
            q: Quat::identity(),
            z_m: 0.0,
        }; MAX_LANES];
        for (l, m) in m.iter_mut().enumerate().take(S::LANES) {
            *m = self.lane_measurement(x, l);
        }
        Some(m)
    }

    /// Every lane's measurement of plant state `x` from the lanes' own (`per`, see
    /// [`Lockstep::lane_measurements`]; `None`: ideal sensors, which measure `x` itself).
    #[inline(always)]
    fn measure_held(
        x: &PlantState<S>,
        per: Option<&[OutputMeasurement<f64>; MAX_LANES]>,
    ) -> OutputMeasurement<S> {
        match per {
            Some(m) => gather_measurement(m),
            None => OutputMeasurement { q: x.q, z_m: x.z_m },
        }
    }

    /// `on_error(l, e)` for the first failed check `e` of each live lane `l` in one
    /// evaluation: its input guards (`ok`), then the stage's checks.
    #[inline(always)]
    fn stage_errors(
        &self,
        pre: &<L::K as LaneLaw<S>>::Prepared,
        ok: Mask<S>,
        st: &quadctl_core::LaneStage<S, <L::K as LaneLaw<S>>::Diag>,
        mut on_error: impl FnMut(usize, quadctl_core::ControlError),
    ) {
        let st_ok = st.ok();
        if all(ok & st_ok) {
            return;
        }
        for l in 0..self.base.views.len() {
            if self.base.dead[l] {
                continue;
            }
            let mut err = None;
            if !mask_lane(ok, l) {
                err = self.law.kernel().prepare_error(pre, l);
            }
            if err.is_none() && !mask_lane(st_ok, l) {
                err = self.law.kernel().stage_error(st, l);
            }
            if let Some(e) = err {
                on_error(l, e);
            }
        }
    }

    /// The law at the start of step `k` (time `t`): each lane's noise draw for the step, its
    /// measurement, the prepared terms, the held terms and the first evaluation (its state
    /// derivative written to `dc`); the views, the runner guards and, at `k = 0`, the motors
    /// (`keep_details` as for [`Lockstep::take`]). Returns the held terms.
    #[inline(always)]
    fn start_step<const AVX2: bool>(
        &mut self,
        k: u64,
        t: f64,
        ex: &Exo<S>,
        x: &mut JointLanes<S, <L::K as LaneLaw<S>>::State>,
        dc: &mut <L::K as LaneLaw<S>>::State,
        keep_details: bool,
    ) -> <L::K as LaneLaw<S>>::Hold {
        if k > 0 {
            // Step 0's draw was taken with the initial state (the errata's held draw).
            for (l, sn) in self.base.sensors.iter_mut().enumerate() {
                if !self.base.dead[l] && !self.base.ideal_sensors[l] {
                    self.base.noise[l] = sn.draw();
                }
            }
        }
        let q_d = x.w.q_d.map(to_f64);
        let r64 = full_reference(&q_d, &ex.rates.0, &ex.rates.1, &ex.alt);
        let r = r64.map(to_elem::<S>);
        let per = self.lane_measurements(&x.w.plant);
        let m = Self::measure_held(&x.w.plant, per.as_ref());
        let flat = self.base.b.flat(t);
        let before = L::before(&x.c);
        let at = At {
            k: Some(k),
            meas: &m,
            plant: &x.w.plant,
            reference: &r,
            flat: &flat,
        };
        let law_call::Staged { pre, ok, hold, st } =
            law_call::stage::<AVX2, S, L>(self.law, &at, &x.c, None, dc);
        let mut failed = [None; MAX_LANES];
        self.stage_errors(&pre, ok, &st, |l, e| failed[l] = Some(e));
        let ev = Evaluation {
            error: &failed,
            plant: Some(&x.w.plant),
            before: &before,
            diag: &st.diag,
            hold: &hold,
            command: &st.command,
            r64: &r64,
        };
        self.take(k, t, &ev, per, keep_details);
        if k == 0 {
            x.w.motors = self.base.motors;
        }
        hold
    }

    /// RK4 over `[t, t + h]` of the joint state `x` into `next` (`d.c` holds the law's state
    /// derivative at the step start; `d` and `xs` are the stages' scratch, derivative and
    /// argument), the law at every stage with the held terms; lanes whose law fails at a stage
    /// stop at its time. Then the runner's guards and the renormalisation, as in sampled mode.
    /// Returns the signals at `t + h`.
    #[inline(always)]
    fn advance_joint<const AVX2: bool>(
        &mut self,
        k: u64,
        ex0: &Exo<S>,
        hold: &<L::K as LaneLaw<S>>::Hold,
        x: &JointOf<S, L>,
        (d, xs): (&mut JointOf<S, L>, &mut JointOf<S, L>),
        next: &mut JointOf<S, L>,
    ) -> Exo<S> {
        let h = self.base.h;
        let t = k as f64 * h;
        let (ex_half, ex1) = (self.exo(k, true), self.exo(k + 1, false));
        let this = &*self;
        d.w = this.world_rate(&x.w, ex0, &this.held, |j, _| this.views[j].rotor_cmd.0);
        let mut fails: [StageFail; MAX_LANES] = [None; MAX_LANES];
        let law = this.law;
        let Ok(()) = rk4_step_in_place(
            x,
            S::splat(to_elem::<S>(h)),
            d,
            xs,
            next,
            #[inline(always)]
            |s, xs, d| {
                let (ts, ex) = match s {
                    Stage::Start => (t, ex0),
                    Stage::Mid => (t + 0.5 * h, &ex_half),
                    Stage::End => ((k + 1) as f64 * h, &ex1),
                };
                let q_d = xs.w.q_d.map(to_f64);
                let r = full_reference(&q_d, &ex.rates.0, &ex.rates.1, &ex.alt).map(to_elem::<S>);
                let m =
                    Self::measure_held(&xs.w.plant, this.lane_measurements(&xs.w.plant).as_ref());
                let flat = this.b.flat(ts);
                let at = At {
                    k: None,
                    meas: &m,
                    plant: &xs.w.plant,
                    reference: &r,
                    flat: &flat,
                };
                let law_call::Staged { pre, ok, st, .. } =
                    law_call::stage::<AVX2, S, L>(law, &at, &xs.c, Some(hold), &mut d.c);
                this.stage_errors(&pre, ok, &st, |l, e| {
                    fails[l].get_or_insert((ts, e));
                });
                let cmd = &st.command;
                d.w = this.world_rate(&xs.w, ex, cmd, |j, l| {
                    this.b.sims[j].actuators.command(&cmd.lane(l).map(to_f64)).0
                });
                Ok::<(), Infallible>(())
            },
        );
        for (l, f) in fails.iter().enumerate() {
            if let Some((ts, e)) = *f
                && !self.base.dead[l]
            {
                self.fail(l, ts, e.into(), k);
            }
        }
        self.settle(k, &mut next.w);
        ex1
    }
}
