//! The plant's step of a lock-step run: RK4 over one step with the command held (the plant
//! (1)/(87) per lane, `q_d` of (7) shared), the actuators (rotor limits, motor lag), the
//! runner's guards in their order and the renormalisation.

use super::lockstep::{Exo, Lanes};
use super::*;

impl<S: Lane> Lanes<'_, S> {
    /// The sampled loop's plant step ([`Lanes::advance`]), one function per lane type and
    /// instruction set, called by every law's copy of the loop (it does not depend on the law):
    /// with `AVX2` (the loop's AVX2 copy, which runs only where the CPU has AVX2) the copy built
    /// for AVX2, else the baseline's. The same bits either way.
    #[inline(always)]
    pub(super) fn plant_step<const AVX2: bool>(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        #[cfg(target_arch = "x86_64")]
        if AVX2 {
            // SAFETY: `AVX2` is set only by the loop's AVX2 copy, which `copies` calls only
            // after `is_x86_feature_detected!("avx2")`.
            return unsafe { self.advance_avx2(k, ex0) };
        }
        self.advance_baseline(k, ex0)
    }

    /// [`Lanes::advance`] for the target's baseline instruction set.
    #[inline(never)]
    fn advance_baseline(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        self.advance(k, ex0)
    }

    /// [`Lanes::advance`] built for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn advance_avx2(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        self.advance(k, ex0)
    }

    /// RK4 over `[t, t + h]`: the plant per lane, `q_d` shared, the command held; then the
    /// runner guards in their order (finite, divergence, norm drift of q and q_d) and the
    /// renormalisation. Returns the exogenous signals at `t + h`.
    #[inline(always)]
    pub(super) fn advance(&mut self, k: u64, ex0: &Exo<S>) -> Exo<S> {
        let h = self.h;
        let (ex_half, ex1) = (self.exo(k, true), self.exo(k + 1, false));
        let (p, held) = (&self.b.plant, self.held);
        let w_d = |ex: &Exo<S>| ex.rates.0.map(to_elem::<S>);
        let (w0, w_half, w1) = (w_d(ex0), w_d(&ex_half), w_d(&ex1));
        let w = World {
            plant: self.x,
            q_d: self.q_d,
            motors: self.motors,
        };
        let this = &*self;
        // `world_rate` with ω_d mapped once per instant, not per stage (this is the hot loop
        // of a sampled campaign: calling `world_rate` here measured 10 % slower).
        let rate = world_stage(
            #[inline(always)]
            |s: Stage, ws: &World<S>, d: &mut World<S>| {
                let (ex, w_d) = match s {
                    Stage::Start => (ex0, &w0),
                    Stage::Mid => (&ex_half, &w_half),
                    Stage::End => (&ex1, &w1),
                };
                let (wrench, motors) = match this.ideal_actuators {
                    true => (held, [S::zero(); 4]),
                    false => this.actuated(&held, &ws.motors, |j, _| this.views[j].rotor_cmd.0),
                };
                d.plant = p.derivative(&ws.plant, &wrench, &ex.dist.0, ex.dist.1);
                d.q_d = ws.q_d.kinematics(w_d);
                d.motors = motors;
                Ok::<_, Infallible>(())
            },
        );
        let (mut d, mut xs, mut wn) = (w, w, w);
        let Ok(()) = rate(Stage::Start, &w, &mut d);
        let Ok(()) = rk4_step_in_place(
            &w,
            S::splat(to_elem::<S>(h)),
            &mut d,
            &mut xs,
            &mut wn,
            rate,
        );
        self.settle(k, &mut wn);
        (self.x, self.q_d, self.motors) = (wn.plant, wn.q_d, wn.motors);
        ex1
    }

    /// The derivative of the world at one stage: the plant under the wrench of the lanes'
    /// commands `cmd` (through each run's actuators; `f_cmd` as for [`Lanes::actuated`]),
    /// `q_d` by (7).
    #[inline(always)]
    pub(super) fn world_rate(
        &self,
        w: &World<S>,
        ex: &Exo<S>,
        cmd: &Command<S>,
        f_cmd: impl Fn(usize, usize) -> [f64; 4],
    ) -> World<S> {
        let (wrench, motors) = match self.ideal_actuators {
            true => (*cmd, [S::zero(); 4]),
            false => self.actuated(cmd, &w.motors, f_cmd),
        };
        World {
            plant: self
                .b
                .plant
                .derivative(&w.plant, &wrench, &ex.dist.0, ex.dist.1),
            q_d: w.q_d.kinematics(&ex.rates.0.map(to_elem::<S>)),
            motors,
        }
    }

    /// After step `k`: the runner guards on the world `w` it reached ([`Lanes::check`]),
    /// then `q` and `q_d` renormalised.
    #[inline(always)]
    pub(super) fn settle(&mut self, k: u64, w: &mut World<S>) {
        self.check(k, &w.plant, &w.q_d);
        let nrm = w.plant.q.norm();
        w.plant.q = w.plant.q.scale(S::one() / nrm);
        let nrm_d = w.q_d.norm();
        w.q_d = w.q_d.scale(c::<Elem<S>>(1.0) / nrm_d);
    }

    /// The wrench the plant gets and the motors' rate, per lane, for actuators that are not
    /// all ideal (the law's wrench for ideal actuators; the mixer (94) of the limited rotor
    /// commands; with motor lag, of the motors' thrusts, which move by `ḟ = (f_cmd − f)/τ_m`).
    /// `f_cmd(j, l)`: the commanded rotor thrusts of lane `l`, whose run (a padding lane's: the
    /// last one) is `j`.
    #[inline(always)]
    pub(super) fn actuated(
        &self,
        held: &Command<S>,
        motors: &[S; 4],
        f_cmd: impl Fn(usize, usize) -> [f64; 4],
    ) -> (Command<S>, [S; 4]) {
        let live = self.views.len();
        let mut per_lane: [Actuated; MAX_LANES] = [(Command::zero(), [0.0; 4]); MAX_LANES];
        // The lanes of `S` only (not all `MAX_LANES`: a mixer per lane is most of this).
        for (l, out) in per_lane.iter_mut().enumerate().take(S::LANES) {
            let j = l.min(live - 1);
            let sim = &self.b.sims[j];
            let f_cmd = &f_cmd(j, l);
            let a = &sim.actuators;
            let m: [f64; 4] = core::array::from_fn(|i| to_f64(lane(motors[i], l)));
            *out = if a.is_ideal() {
                (held.lane(l).map(to_f64), [0.0; 4])
            } else if a.time_constant_s > 0.0 {
                (sim.mixer.wrench(&m), a.rate(&m, f_cmd))
            } else {
                (sim.mixer.wrench(f_cmd), [0.0; 4])
            };
        }
        let g = |f: &dyn Fn(&Actuated) -> f64| gather::<S>(|l| to_elem::<S>(f(&per_lane[l])));
        (
            Command {
                thrust_n: g(&|w| w.0.thrust_n),
                torque_nm: v3(|i| g(&|w| w.0.torque_nm[i])),
            },
            core::array::from_fn(|i| g(&|w| w.1[i])),
        )
    }

    /// The runner guards after step `k`, per live lane.
    #[inline(always)]
    pub(super) fn check(&mut self, k: u64, xn: &PlantState<S>, qdn: &Quat<Elem<S>>) {
        let t_next = (k + 1) as f64 * self.h;
        let finite_l = finite(xn.finiteness_sum());
        let qd_finite = qdn.to_array().iter().all(|v| v.is_finite());
        let inside = inside_bounds(xn);
        let nrm = xn.q.norm();
        let tol = self.b.sims[0].step.norm_drift_tol;
        let drift_d = to_f64((qdn.norm() - c::<Elem<S>>(1.0)).abs());
        let quick = all(finite_l & inside) && qd_finite && drift_d <= tol;
        for l in 0..self.views.len() {
            if self.dead[l] {
                continue;
            }
            let drift = to_f64((lane(nrm, l) - c::<Elem<S>>(1.0)).abs());
            if quick && drift <= tol {
                continue;
            }
            let pl = xn.lane(l).map(to_f64);
            let kind = if !(mask_lane(finite_l, l) || pl.is_finite()) || !qd_finite {
                Some(SimErrorKind::NonFiniteState)
            } else if let Some(kind) = divergence(&pl).filter(|_| !mask_lane(inside, l)) {
                Some(kind)
            } else if drift > tol {
                Some(SimErrorKind::NormDrift {
                    which: Which::Q,
                    drift,
                    tol,
                })
            } else if drift_d > tol {
                Some(SimErrorKind::NormDrift {
                    which: Which::Qd,
                    drift: drift_d,
                    tol,
                })
            } else {
                None
            };
            if let Some(kind) = kind {
                self.fail(l, t_next, kind, k + 1);
            }
        }
    }
}
