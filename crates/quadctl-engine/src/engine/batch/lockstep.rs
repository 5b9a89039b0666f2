//! One lock-step run between two steps: the lanes' plant, law state, sensors, actuators and
//! views, and the sampled-data loop's step (the law's tick every `steps_per_tick` steps; the
//! plant's RK4 step is in `plant_step`, the continuous loop's step in `continuous`).

use super::*;

/// The exogenous signals at one instant: `ω_d`, `ω̇_d` of (7) and the altitude reference (the
/// simulator's `f64`), and the disturbance per lane.
#[derive(Clone, Copy)]
pub(super) struct Exo<S> {
    pub(super) rates: (Vector3<f64>, Vector3<f64>),
    pub(super) alt: AltitudeSample,
    pub(super) dist: (Vector3<S>, S),
}

/// A lock-step run between two steps: its law (its state and last evaluation, behind `dyn`)
/// and [`Lanes`] for the rest.
pub(super) struct Lockstep<'a, 'l, S: Lane> {
    /// Everything but the law: the lanes' plant, sensors, actuators, views and outcomes.
    pub(super) base: Lanes<'a, S>,
    pub(super) law: &'l mut dyn LawRun<S>,
    /// The last evaluation's details. Kept only when an observer reads them before the next
    /// evaluation.
    pub(super) details: Option<Details<S>>,
}

/// What a lock-step run holds besides its law: the lanes' plant, `q_d`, sensors, actuators,
/// views and outcomes. Its plant step (`plant_step`) is compiled once per lane type and
/// instruction set, not once per law.
pub(super) struct Lanes<'a, S: Lane> {
    pub(super) b: &'a Batch<S>,
    pub(super) h: f64,
    /// Lanes that have stopped (padding lanes from the start).
    pub(super) dead: [bool; MAX_LANES],
    pub(super) out: Vec<Option<RunOutcome>>,
    pub(super) x: PlantState<S>,
    pub(super) q_d: Quat<Elem<S>>,
    pub(super) views: Vec<LaneView>,
    /// Per lane whether its view holds the last evaluation's details already.
    pub(super) fresh: [bool; MAX_LANES],
    pub(super) e0_prev: Vec<Option<f64>>,
    /// Each run's guard on e0's sign (its law's declaration, `RunnerGuards::e0_sign_flip`).
    pub(super) e0_guard: Vec<Option<quadctl_core::AttitudeSingularity>>,
    pub(super) held: Command<S>,
    /// Each run's sensors (noise stream, delay line, oversampling), one stream per run.
    pub(super) sensors: Vec<Sensors>,
    /// Plant steps between oversampled sensor samples, per run (0: no oversampling).
    pub(super) steps_per_sample: Vec<u64>,
    pub(super) motors: [S; 4],
    /// Whether every run's actuators are ideal (the plant gets the law's wrench).
    pub(super) ideal_actuators: bool,
    /// Per run: ideal sensors.
    pub(super) ideal_sensors: Vec<bool>,
    /// Continuous mode: each run's noise draw of the current step, held over its stages.
    pub(super) noise: Vec<NoiseDraw>,
    /// The shared signals on the step grid (`None`: evaluated at each step).
    pub(super) refs: Option<Rc<RefTable>>,
    /// Lane-steps counted into [`crate::progress`] so far.
    pub(super) counted: u64,
}

impl<'a, S: Lane> core::ops::Deref for Lockstep<'a, '_, S> {
    type Target = Lanes<'a, S>;
    #[inline(always)]
    fn deref(&self) -> &Lanes<'a, S> {
        &self.base
    }
}

impl<S: Lane> core::ops::DerefMut for Lockstep<'_, '_, S> {
    #[inline(always)]
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut self.base
    }
}

impl<'a, 'l, S: Lane> Lockstep<'a, 'l, S> {
    /// The lanes at t = 0: initial plant states, initial controller states by each run's own
    /// law, and the views.
    pub(super) fn start(b: &'a Batch<S>, law: &'l mut dyn LawRun<S>) -> Self {
        let sims = &b.sims;
        let live = sims.len();
        let at = |l: usize| &sims[l.min(live - 1)];
        let x = gather_plant::<S>(|l| {
            let mut p = *at(l).initial();
            p.q = p.q.normalized().unwrap_or(p.q);
            p
        });
        let q_d64 = sims[0].attitude_ref.q_d0();
        let q_d = q_d64.map(to_elem::<S>);
        let (rates0, alt0) = (
            sims[0].attitude_ref.rates(0.0),
            sims[0].altitude_ref.at(0.0),
        );
        let mut dead = [true; MAX_LANES];
        dead[..live].fill(false);
        let mut out = vec![None; live];
        let r0 = full_reference(&q_d.map(to_f64), &rates0.0, &rates0.1, &alt0).map(to_elem::<S>);
        let flat0 = b.flat(0.0);
        let mut sensors: Vec<Sensors> = sims
            .iter()
            .map(|s| Sensors::new(&s.sensors, s.seed).with_oversampling(s.sensor_oversampling()))
            .collect();
        let mut noise = vec![NoiseDraw::default(); live];
        for l in 0..S::LANES {
            let pl = x.lane(l);
            // The first measurement: one noise draw on the initial state.
            let meas = match sensors.get_mut(l) {
                Some(sn) => {
                    let (m, n) = first_measurement::<S>(sn, &pl);
                    noise[l] = n;
                    m
                }
                None => OutputMeasurement {
                    q: pl.q,
                    z_m: pl.z_m,
                },
            };
            let input = LaneInput {
                meas,
                plant: &pl,
                reference: &r0,
                flat: &flat0,
            };
            match law.initial(l, &input) {
                Ok(()) => {}
                Err(err) if l < live => {
                    dead[l] = true;
                    out[l] = Some(RunOutcome::stopped(0, 0.0, err.into(), 0.0));
                }
                Err(_) => {}
            }
        }
        law.commit_initial();
        let views = (0..live)
            .map(|l| {
                let plant = x.lane(l).map(to_f64);
                LaneView::at_start(
                    JointState {
                        plant,
                        q_d: q_d64,
                        ctrl: law.initial_view(l),
                        motors_n: [0.0; 4],
                    },
                    truth(exact(&plant), &plant, &q_d64, &rates0, &alt0),
                )
            })
            .collect();
        Self {
            base: Lanes {
                b,
                h: sims[0].step.step_s,
                dead,
                out,
                x,
                q_d,
                views,
                fresh: [false; MAX_LANES],
                e0_prev: vec![None; live],
                e0_guard: (0..live)
                    .map(|l| law.runner_guards(l).e0_sign_flip)
                    .collect(),
                held: Command {
                    thrust_n: S::zero(),
                    torque_nm: Vector3::zeros(),
                },
                steps_per_sample: sims
                    .iter()
                    .zip(&sensors)
                    .map(|(s, sn)| match s.mode {
                        Mode::Sampled { steps_per_tick } => {
                            steps_per_tick / u64::from(sn.oversampling())
                        }
                        Mode::Continuous => 0,
                    })
                    .collect(),
                ideal_sensors: sims.iter().map(|s| s.sensors.is_ideal()).collect(),
                sensors,
                noise,
                motors: [S::zero(); 4],
                ideal_actuators: sims.iter().all(|s| s.actuators.is_ideal()),
                refs: ref_table(&sims[0], sims[0].step_count(), sims[0].step.step_s, &b.dist),
                counted: 0,
            },
            law,
            details: None,
        }
    }

    /// The loop over `n` steps, in either mode: at each step the law (sampled: a controller
    /// tick every `steps_per_tick` steps, the command held in between; continuous: the law at
    /// the step's start, its `sgn` terms held), the observers, then RK4 over the step (sampled:
    /// the plant, `q_d` and the motors; continuous: the joint state, the law at every stage).
    #[inline(always)]
    pub(super) fn steps<const AVX2: bool, O: Observer>(
        &mut self,
        n: u64,
        mode: Mode,
        obs: &mut [O],
    ) {
        let mut ex0 = self.exo(0, false);
        for k in 0..=n {
            if self.base.dead.iter().all(|d| *d) {
                break;
            }
            let t = k as f64 * self.base.h;
            self.show_state();
            match mode {
                Mode::Sampled { steps_per_tick } => {
                    if k % steps_per_tick == 0 {
                        let keep = self.reads_details(k..k + steps_per_tick, obs);
                        let tick_s = steps_per_tick as f64 * self.base.h;
                        self.tick::<AVX2>(k, t, tick_s, &ex0, keep);
                    } else {
                        self.oversample(k);
                    }
                }
                Mode::Continuous => {
                    let keep = self.reads_details(k..k + 1, obs);
                    self.start_step::<AVX2>(k, t, &ex0, keep);
                }
            }
            self.observe(k, t, &ex0, obs);
            if k == n {
                break;
            }
            if (k + 1) % crate::progress::CHUNK == 0 {
                let lanes = self.base.b.sims.len() as u64;
                crate::progress::add(crate::progress::CHUNK * lanes);
                self.base.counted += crate::progress::CHUNK * lanes;
            }
            ex0 = match mode {
                Mode::Continuous => self.advance_joint::<AVX2>(k, &ex0),
                Mode::Sampled { .. } => self.base.plant_step::<AVX2>(k, &ex0),
            };
        }
    }

    /// Whether a live lane's observer reads the details at a step of `ks` (the steps until the
    /// next evaluation): if none does, the evaluation's details are not kept.
    #[inline(always)]
    pub(super) fn reads_details<O: Observer>(&self, ks: core::ops::Range<u64>, obs: &[O]) -> bool {
        obs.iter()
            .zip(&self.base.dead)
            .any(|(o, dead)| !dead && o.reads_details_in(ks.clone()))
    }

    /// The plant state and `q_d` each live lane's observer is shown (the joint state's plant part).
    #[inline(always)]
    pub(super) fn show_state(&mut self) {
        let q_d = self.base.q_d.map(to_f64);
        for (l, v) in self.base.views.iter_mut().enumerate() {
            if !self.base.dead[l] {
                v.state.plant = self.base.x.lane(l).map(to_f64);
                v.state.q_d = q_d;
                v.state.motors_n = self.base.motors.map(|m| to_f64(lane(m, l)));
            }
        }
    }

    /// A controller tick at step `k` (time `t`) of period `tick_s`: every lane's command, held
    /// until the next tick, and its controller state advanced (`keep_details`: as for
    /// [`Lockstep::take`]).
    #[inline(always)]
    pub(super) fn tick<const AVX2: bool>(
        &mut self,
        k: u64,
        t: f64,
        tick_s: f64,
        ex: &Exo<S>,
        keep_details: bool,
    ) {
        let (r64, r) = reference(&self.base.q_d, ex);
        let meas = self.measure(t);
        let m = Self::measure_held(&self.base.x, meas.as_ref());
        let flat = self.base.b.flat(t);
        if k == 0 {
            self.first_state(t, &m, &r, &flat);
        }
        let at = At {
            k: Some(k),
            meas: &m,
            plant: &self.base.x,
            reference: &r,
            flat: &flat,
        };
        let h = S::splat(to_elem::<S>(tick_s));
        let command = self.law.tick(AVX2, &at, h, &self.base.dead);
        self.take(k, t, &command, &r64, meas, keep_details);
    }

    /// After the law's evaluation at step `k` (time `t`, reference `r64`; every lane's `command`),
    /// for each live lane: its error
    /// stops it; else the runner guard on e0's sign (the law's declaration), then its view's
    /// held terms, command and rotor commands. The details (the input with the lanes'
    /// measurements `meas`, `None` for ideal sensors; the diagnostics) are kept for the
    /// views that read them ([`Lockstep::observe`]) when `keep_details` (an observer reads
    /// them before the next evaluation), else dropped. The command is held; at `k = 0` the
    /// motors start at the first commanded thrusts (the vehicle is armed at t = 0).
    #[inline(always)]
    pub(super) fn take(
        &mut self,
        k: u64,
        t: f64,
        command: &Command<S>,
        r64: &FullReference<f64>,
        meas: Option<[OutputMeasurement<f64>; MAX_LANES]>,
        keep_details: bool,
    ) {
        let mut lanes = [LaneOutcome::NONE; MAX_LANES];
        self.law.outcomes(&self.base.dead, &mut lanes);
        for (l, lane) in lanes.iter().enumerate().take(self.base.views.len()) {
            if self.base.dead[l] {
                continue;
            }
            if let Some(err) = lane.error {
                self.base.fail(l, t, err.into(), k);
                continue;
            }
            let at = self.base.e0_guard[l];
            if let Err(kind) = e0_flip_check(at, &mut self.base.e0_prev[l], lane.e0) {
                self.base.fail(l, t, kind, k);
                continue;
            }
            let lane_command = command.lane(l).map(to_f64);
            let v = &mut self.base.views[l];
            v.hold = lane.hold;
            v.command = lane_command;
            v.rotor_cmd = self.base.b.sims[l].actuators.command(&lane_command);
            self.base.fresh[l] = false;
        }
        // Assigned only when kept (building `None` in place measured a copy of the whole struct).
        if keep_details {
            self.details = Some(Details {
                r64: *r64,
                plant: self.base.x,
                meas,
            });
        } else if self.details.is_some() {
            self.details = None;
        }
        self.base.held = *command;
        if k == 0 {
            let live = self.base.views.len();
            let f =
                |l: usize, i: usize| to_elem::<S>(self.base.views[l.min(live - 1)].rotor_cmd.0[i]);
            self.base.motors = core::array::from_fn(|i| gather(|l| f(l, i)));
        }
    }

    /// The controller state the first tick starts from: as `Sampled::step` does, each law's
    /// initial state from the first tick's input (with noisy sensors another draw than the one
    /// the run's start was checked with). A lane whose law rejects it stops at `t`.
    pub(super) fn first_state(
        &mut self,
        t: f64,
        m: &OutputMeasurement<S>,
        r: &FullReference<Elem<S>>,
        flat: &FlatSample<Elem<S>>,
    ) {
        let live = self.base.views.len();
        for l in 0..S::LANES {
            let plant = self.base.x.lane(l);
            let input = LaneInput {
                meas: OutputMeasurement {
                    q: m.q.map(|x| lane(x, l)),
                    z_m: lane(m.z_m, l),
                },
                plant: &plant,
                reference: r,
                flat,
            };
            match self.law.initial(l, &input) {
                Ok(()) => {}
                Err(err) if l < live && !self.base.dead[l] => self.base.fail(l, t, err.into(), 0),
                Err(_) => {}
            }
        }
        self.law.commit_initial();
    }

    /// Each lane's measurement at a tick at `t`: its own sensors' (noise, bias, quantisation,
    /// delay, oversampling mean), by `Sensors::at_tick`; the true state for
    /// ideal sensors and stopped lanes, the last run's for padding lanes. `None` when every
    /// run's sensors are ideal (the lanes' plant state is the measurement).
    #[inline(always)]
    pub(super) fn measure(&mut self, t: f64) -> Option<[OutputMeasurement<f64>; MAX_LANES]> {
        if self.base.ideal_sensors.iter().all(|i| *i) {
            return None;
        }
        // The plant state of each live lane at this step is its view's (set by `show_state`);
        // padding lanes take the last run's.
        let live = self.base.views.len();
        let mut out = [exact(&self.base.views[live - 1].state.plant); MAX_LANES];
        for (m, v) in out.iter_mut().zip(&self.base.views) {
            *m = exact(&v.state.plant);
        }
        for (l, sn) in self.base.sensors.iter_mut().enumerate() {
            // Ideal sensors measure the true state (`Sensors::at_tick` returns it exactly).
            if !self.base.dead[l] && !self.base.ideal_sensors[l] {
                out[l] = sn.at_tick(t, &out[l].q, out[l].z_m);
            }
        }
        Some(out)
    }

    /// Between ticks: the oversampling sensors' samples at their instants (step `k`).
    #[inline(always)]
    pub(super) fn oversample(&mut self, k: u64) {
        for (l, sn) in self.base.sensors.iter_mut().enumerate() {
            let n = self.base.steps_per_sample[l];
            if !self.base.dead[l] && sn.oversampling() > 1 && n > 0 && k.is_multiple_of(n) {
                let p = self.base.x.lane(l).map(to_f64);
                sn.oversample(&p.q, p.z_m);
            }
        }
    }

    /// Each live lane's observer sees step `k`, with the law's state (the last tick's, or the
    /// step's start when continuous) where it reads it ([`Observer::reads_law_state`]), and the details (the last
    /// evaluation's input and diagnostics, the step's disturbance) where it reads them
    /// ([`Observer::reads_details`]), extracted from the lanes once per evaluation.
    #[inline(always)]
    pub(super) fn observe<O: Observer>(&mut self, k: u64, t: f64, ex: &Exo<S>, obs: &mut [O]) {
        // The trajectory at this step, evaluated once for the views that read the details.
        let mut flat: Option<FlatSample<f64>> = None;
        for l in 0..self.base.views.len() {
            if self.base.dead[l] {
                continue;
            }
            let v = &mut self.base.views[l];
            if obs[l].reads_law_state(k) {
                self.law.write_state(l, &mut v.state.ctrl);
            }
            if obs[l].reads_details(k) {
                if let Some(d) = self.details.as_ref().filter(|_| !self.base.fresh[l]) {
                    let plant = d.plant.lane(l).map(to_f64);
                    let meas = d.meas.map_or_else(|| exact(&plant), |m| m[l]);
                    v.input = SensorReading::new(meas, &plant, d.r64);
                    v.diag = self.law.diag_view(l);
                    self.base.fresh[l] = true;
                }
                let f = |x: S| to_f64(lane(x, l));
                v.dist = DisturbanceValue {
                    torque_nm: ex.dist.0.map(f),
                    force_z_n: f(ex.dist.1),
                };
            }
            let reads = obs[l].reads_details(k);
            let position_ref = match &self.base.b.sims[0].trajectory {
                Some(tr) if reads => Some(&*flat.get_or_insert_with(|| tr.at(t))),
                _ => None,
            };
            let command = v.command;
            let (rotor_cmd_n, saturated) = v.rotor_cmd;
            if k == 0 {
                v.state.motors_n = rotor_cmd_n;
            }
            obs[l].on_step(&StepView {
                k,
                t_s: t,
                state: &v.state,
                input: &v.input,
                hold: &v.hold,
                command: &command,
                diag: &v.diag,
                rotor_n: match self.base.b.sims[l].actuators.time_constant_s > 0.0 {
                    true => v.state.motors_n,
                    false => rotor_cmd_n,
                },
                rotor_cmd_n,
                saturated,
                disturbance: &v.dist,
                altitude_ref: &ex.alt,
                omega_d_rad_s: &ex.rates.0,
                position_ref,
            });
        }
    }
}

/// The full reference at an instant (`q_d` of (7) and the exogenous signals `ex`), in `f64` (what
/// the views show) and at the batch's precision (what the law reads).
#[inline(always)]
pub(super) fn reference<S: Lane>(
    q_d: &Quat<Elem<S>>,
    ex: &Exo<S>,
) -> (FullReference<f64>, FullReference<Elem<S>>) {
    let r64 = full_reference(&q_d.map(to_f64), &ex.rates.0, &ex.rates.1, &ex.alt);
    (r64, r64.map(to_elem::<S>))
}

impl<S: Lane> Lanes<'_, S> {
    /// The exogenous signals at step `k` (`half`: at `k·h + h/2`), from the table when there is
    /// one; the same values as [`Batch::exo`] at that instant.
    #[inline(always)]
    pub(super) fn exo(&self, k: u64, half: bool) -> Exo<S> {
        let t = k as f64 * self.h;
        let t = if half { t + 0.5 * self.h } else { t };
        match &self.refs {
            Some(r) => {
                let a = if half { &r.half } else { &r.full }[k as usize];
                Exo {
                    rates: a.rates,
                    alt: a.alt,
                    dist: self.b.dist.at_known(t, Some((r.wave, a.sin))),
                }
            }
            None => self.b.exo(t),
        }
    }

    pub(super) fn fail(&mut self, l: usize, t_s: f64, kind: SimErrorKind, steps: u64) {
        self.dead[l] = true;
        self.out[l] = Some(RunOutcome::stopped(steps, t_s, kind, 0.0));
    }
}
