//! The paper's continuous-time loop in lock step: the law inside the joint RK4 of every lane
//! (plant, `q_d`, the law's state and the motors), as one run is integrated (errata,
//! "How to integrate"). At the start of each step every lane draws its sensor noise (held over
//! the step's stages) and its law is prepared and evaluated, its `sgn(·)` terms held; at each of
//! the three later stages the law is prepared again on that stage's measurement and reference
//! and evaluated with the held terms. A lane whose law fails at a stage stops at that stage's
//! time, as the run alone does; the other lanes go on.

use super::*;
use quadctl_core::ode::rk4_weights;

use law_run::StageFail;

impl<S: Lane> Lockstep<'_, '_, S> {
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
    pub(super) fn measure_held(
        x: &PlantState<S>,
        per: Option<&[OutputMeasurement<f64>; MAX_LANES]>,
    ) -> OutputMeasurement<S> {
        match per {
            Some(m) => gather_measurement(m),
            None => OutputMeasurement { q: x.q, z_m: x.z_m },
        }
    }

    /// The law at the start of step `k` (time `t`): each lane's noise draw for the step, its
    /// measurement, and the law's first evaluation (its `sgn` terms held over the step, its
    /// state derivative kept for the step's RK4); the views, the runner guards and, at
    /// `k = 0`, the motors (`keep_details` as for [`Lockstep::take`]).
    #[inline(always)]
    pub(super) fn start_step<const AVX2: bool>(
        &mut self,
        k: u64,
        t: f64,
        ex: &Exo<S>,
        keep_details: bool,
    ) {
        if k > 0 {
            // Step 0's draw was taken with the initial state (the errata's held draw).
            for (l, sn) in self.base.sensors.iter_mut().enumerate() {
                if !self.base.dead[l] && !self.base.ideal_sensors[l] {
                    self.base.noise[l] = sn.draw();
                }
            }
        }
        let (r64, r) = reference(&self.base.q_d, ex);
        let per = self.lane_measurements(&self.base.x);
        let m = Self::measure_held(&self.base.x, per.as_ref());
        let flat = self.base.b.flat(t);
        let at = At {
            k: Some(k),
            meas: &m,
            plant: &self.base.x,
            reference: &r,
            flat: &flat,
        };
        let command = self.law.start_stage(AVX2, &at, &self.base.dead);
        self.take(k, t, &command, &r64, per, keep_details);
    }

    /// RK4 over continuous step `k` (`[t, t + h]`) of the joint state: the world (plant,
    /// `q_d`, motors) here and the law's state by the law, with `rk4_step_in_place`'s
    /// arithmetic component by component; the law at every stage with the held terms of the
    /// step's start ([`Lockstep::start_step`], which also left the law's derivative there).
    /// Lanes whose law fails at a stage stop at its time. Then the runner's guards and the
    /// renormalisation, as in sampled mode. Returns the signals at `t + h`.
    #[inline(always)]
    pub(super) fn advance_joint<const AVX2: bool>(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        let h = self.base.h;
        let t = k as f64 * h;
        let (ex_half, ex1) = (self.exo(k, true), self.exo(k + 1, false));
        let x = World {
            plant: self.base.x,
            q_d: self.base.q_d,
            motors: self.base.motors,
        };
        let held = self.base.held;
        let mut d = self.world_rate(&x, ex0, &held, |j, _| self.views[j].rotor_cmd.0);
        let hs = S::splat(to_elem::<S>(h));
        let w = rk4_weights(hs);
        let mut next = x.add_scaled(w.sixth, &d);
        let mut xs = x.add_scaled(w.half, &d);
        self.law.rk4_begin(hs);
        let mut fails: [StageFail; MAX_LANES] = [None; MAX_LANES];
        // The stages after the start: weight of the derivative in the result, and the next
        // stage's argument.
        let stages = [
            (Stage::Mid, w.third, Some(w.half)),
            (Stage::Mid, w.third, Some(hs)),
            (Stage::End, w.sixth, None),
        ];
        for (s, weight, arg) in stages {
            let (ts, ex) = match s {
                Stage::Start => (t, ex0),
                Stage::Mid => (t + 0.5 * h, &ex_half),
                Stage::End => ((k + 1) as f64 * h, &ex1),
            };
            let (_, r) = reference(&xs.q_d, ex);
            let m = Self::measure_held(&xs.plant, self.lane_measurements(&xs.plant).as_ref());
            let flat = self.base.b.flat(ts);
            let at = At {
                k: None,
                meas: &m,
                plant: &xs.plant,
                reference: &r,
                flat: &flat,
            };
            let cmd = &self
                .law
                .rk4_stage(AVX2, &at, &self.base.dead, ts, &mut fails);
            d = self.world_rate(&xs, ex, cmd, |j, l| {
                self.b.sims[j].actuators.command(&cmd.lane(l).map(to_f64)).0
            });
            next = next.add_scaled(weight, &d);
            if let Some(a) = arg {
                xs = x.add_scaled(a, &d);
            }
            self.law.rk4_accumulate(weight, arg);
        }
        self.law.rk4_finish();
        for (l, f) in fails.iter().enumerate() {
            if let Some((ts, e)) = *f
                && !self.base.dead[l]
            {
                self.base.fail(l, ts, e.into(), k);
            }
        }
        self.base.settle(k, &mut next);
        (self.base.x, self.base.q_d, self.base.motors) = (next.plant, next.q_d, next.motors);
        ex1
    }
}
