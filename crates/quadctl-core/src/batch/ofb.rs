//! The paper's controller ([`crate::ofb::Xian2015Ofb`]) for `L` runs in lock step: one
//! discrete-time tick ([`crate::Sampled::step`]) of every lane at once, structure of arrays.
//! The lanes share the reference (so the NN hidden layer σ(V̄ᵀχ) of (37) is computed once per
//! tick), the tick period and the kinds of switching element; gains, guards and states are per
//! lane. Lane `l` reproduces the scalar tick of run `l` bit for bit (tested in `quadctl-sim`).

// Lane loops index several arrays in lock step; an index is clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use core::convert::Infallible;

use nalgebra::SVector;

use super::lanes::{Lanes, Mask, QuatL, V3, attitude_error};
use crate::controller::Command;
use crate::error::{ControlError, Term};
use crate::ode::{OdeState, rk4_step_in_place};
use crate::ofb::{
    Guards, NN_HIDDEN, OfbDiag, OfbState, SwitchHold, TrackingReference, Xian2015Ofb,
    Xian2015Params, check_reference, nn,
};
use crate::scalar::{sat, sgn};
use crate::switching::Switching;

/// Why runs cannot share a batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum BatchError {
    #[error("lanes differ in {0}, which a batch shares")]
    Differ(&'static str),
}

impl BatchError {
    /// The configuration key the lanes differ in.
    pub fn field(&self) -> &'static str {
        match self {
            BatchError::Differ(f) => f,
        }
    }
}

/// Which switching element (the kind is shared by a batch, its width φ is per lane).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum SwitchKind {
    Sign,
    Saturation,
    Tanh,
}

fn kind(s: &Switching<f64>) -> (SwitchKind, f64) {
    match *s {
        Switching::Sign => (SwitchKind::Sign, 1.0),
        Switching::Saturation { phi } => (SwitchKind::Saturation, phi),
        Switching::Tanh { phi } => (SwitchKind::Tanh, phi),
    }
}

/// [`Switching::apply`] per lane.
#[inline(always)]
fn switch<const L: usize>(k: SwitchKind, phi: Lanes<L>, s: Lanes<L>, held: Lanes<L>) -> Lanes<L> {
    match k {
        SwitchKind::Sign => held,
        SwitchKind::Saturation => (s / phi).map(sat),
        SwitchKind::Tanh => (s / phi).map(nalgebra::ComplexField::tanh),
    }
}

/// The state of (29), (37), (38), (70) per lane; `w_hat[j][i]` is `Ŵ(i, j)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbStateL<const L: usize> {
    pub e_f: V3<L>,
    pub p: V3<L>,
    pub xi2: V3<L>,
    pub w_hat: [[Lanes<L>; NN_HIDDEN]; 3],
    pub e_fz: Lanes<L>,
    pub p_z: Lanes<L>,
}

impl<const L: usize> OfbStateL<L> {
    pub fn from_lanes(s: &[OfbState<f64>; L]) -> Self {
        let v = |f: fn(&OfbState<f64>) -> nalgebra::Vector3<f64>| {
            V3::from_fn(|l| {
                let x = f(&s[l]);
                [x.x, x.y, x.z]
            })
        };
        Self {
            e_f: v(|x| x.e_f),
            p: v(|x| x.p),
            xi2: v(|x| x.xi2),
            w_hat: core::array::from_fn(|j| {
                core::array::from_fn(|i| Lanes::from_fn(|l| s[l].w_hat[(i, j)]))
            }),
            e_fz: Lanes::from_fn(|l| s[l].e_fz),
            p_z: Lanes::from_fn(|l| s[l].p_z),
        }
    }

    /// Writes lane `l` into `out` (no temporary).
    #[inline]
    pub fn write_lane(&self, l: usize, out: &mut OfbState<f64>) {
        for (d, s) in [
            (&mut out.e_f, &self.e_f),
            (&mut out.p, &self.p),
            (&mut out.xi2, &self.xi2),
        ] {
            d.x = s.x.0[l];
            d.y = s.y.0[l];
            d.z = s.z.0[l];
        }
        for j in 0..3 {
            for i in 0..NN_HIDDEN {
                out.w_hat[(i, j)] = self.w_hat[j][i].0[l];
            }
        }
        out.e_fz = self.e_fz.0[l];
        out.p_z = self.p_z.0[l];
    }

    /// Lane `l` as the scalar state.
    pub fn lane(&self, l: usize) -> OfbState<f64> {
        let mut o = OfbState::zeros();
        self.write_lane(l, &mut o);
        o
    }

    /// The scalar state's finiteness sum of all components (finite exactly when the scalar
    /// `is_finite` holds).
    #[inline(always)]
    fn finiteness_sum(&self) -> Lanes<L> {
        let mut w = Lanes::zero();
        for col in &self.w_hat {
            for v in col {
                w = w + *v;
            }
        }
        self.e_f.sum() + self.p.sum() + self.xi2.sum() + w + self.e_fz + self.p_z
    }

    /// Lanes where `keep` is set take `other`'s value (a failed lane keeps its old state).
    #[inline(always)]
    fn keep(&mut self, keep: &Mask<L>, other: &Self) {
        let s = |a: Lanes<L>, b: Lanes<L>| b.select(keep, a);
        let v = |a: V3<L>, b: V3<L>| a.zip(b, s);
        self.e_f = v(self.e_f, other.e_f);
        self.p = v(self.p, other.p);
        self.xi2 = v(self.xi2, other.xi2);
        for j in 0..3 {
            for i in 0..NN_HIDDEN {
                self.w_hat[j][i] = s(self.w_hat[j][i], other.w_hat[j][i]);
            }
        }
        self.e_fz = s(self.e_fz, other.e_fz);
        self.p_z = s(self.p_z, other.p_z);
    }
}

/// The scalar [`OfbState`]'s `add_scaled` per lane, in place (the batch state is large).
impl<const L: usize> OdeState<f64> for OfbStateL<L> {
    #[inline(always)]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        let mut o = *self;
        o.axpy(k, d);
        o
    }

    /// In place: `self ← x + d·k` (the scalar `x.add_scaled(k, d)`).
    #[inline(always)]
    fn set_scaled(&mut self, x: &Self, k: f64, d: &Self) {
        self.e_f = x.e_f.add_scaled(k, &d.e_f);
        self.p = x.p.add_scaled(k, &d.p);
        self.xi2 = x.xi2.add_scaled(k, &d.xi2);
        for j in 0..3 {
            for i in 0..NN_HIDDEN {
                self.w_hat[j][i] = x.w_hat[j][i] + d.w_hat[j][i] * k;
            }
        }
        self.e_fz = x.e_fz + d.e_fz * k;
        self.p_z = x.p_z + d.p_z * k;
    }

    /// In place: `self ← self + d·k`.
    #[inline(always)]
    fn axpy(&mut self, k: f64, d: &Self) {
        self.e_f = self.e_f.add_scaled(k, &d.e_f);
        self.p = self.p.add_scaled(k, &d.p);
        self.xi2 = self.xi2.add_scaled(k, &d.xi2);
        for j in 0..3 {
            for i in 0..NN_HIDDEN {
                self.w_hat[j][i] = self.w_hat[j][i] + d.w_hat[j][i] * k;
            }
        }
        self.e_fz = self.e_fz + d.e_fz * k;
        self.p_z = self.p_z + d.p_z * k;
    }
}

/// What each lane measures at a tick (no velocities, as [`crate::ofb::OutputMeasurement`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeasL<const L: usize> {
    pub q: QuatL<L>,
    pub z_m: Lanes<L>,
}

/// One tick of every lane: the command held until the next tick, diagnostics, held signs and
/// the error of each lane whose tick failed (its state is then left as it was).
#[derive(Clone, Copy, Debug)]
pub struct TickL<const L: usize> {
    pub thrust_n: Lanes<L>,
    pub torque_nm: V3<L>,
    pub e_q: QuatL<L>,
    pub e_z_m: Lanes<L>,
    pub r_f: V3<L>,
    pub r_fz: Lanes<L>,
    pub n_hat: V3<L>,
    pub tau_eq: V3<L>,
    pub u_eq_n: Lanes<L>,
    pub tilt: Lanes<L>,
    /// `sgn(e_v + e_f)` per axis and `sgn(e_z + e_fz)`.
    pub hold: [Lanes<L>; 4],
    pub error: [Option<ControlError>; L],
}

impl<const L: usize> TickL<L> {
    /// Lane `l` as the scalar tick's command, diagnostics and held terms.
    pub fn lane(&self, l: usize) -> (Command<f64>, OfbDiag<f64>, SwitchHold<f64>) {
        let v = |x: &V3<L>| nalgebra::Vector3::from(x.lane(l));
        (
            Command {
                thrust_n: self.thrust_n.0[l],
                torque_nm: v(&self.torque_nm),
            },
            OfbDiag {
                e_q: self.e_q.lane(l),
                e_z_m: self.e_z_m.0[l],
                r_f: v(&self.r_f),
                r_fz: self.r_fz.0[l],
                n_hat: v(&self.n_hat),
                tau_eq: v(&self.tau_eq),
                u_eq_n: self.u_eq_n.0[l],
                tilt: self.tilt.0[l],
            },
            SwitchHold {
                attitude: nalgebra::Vector3::new(
                    self.hold[0].0[l],
                    self.hold[1].0[l],
                    self.hold[2].0[l],
                ),
                altitude: self.hold[3].0[l],
            },
        )
    }
}

/// Per-lane gains and guards of [`Xian2015Params`].
#[derive(Clone, Copy, Debug, PartialEq)]
struct ParamsL<const L: usize> {
    k1: V3<L>,
    k2p1: Lanes<L>,
    k1z: Lanes<L>,
    k2zp1: Lanes<L>,
    gain: [Lanes<L>; NN_HIDDEN],
    eps1: Lanes<L>,
    eps2: Lanes<L>,
    gravity_ff: Lanes<L>,
    att_phi: Lanes<L>,
    alt_phi: Lanes<L>,
    guards: [Guards<f64>; L],
}

/// One stage's evaluation (the scalar `eval_prepared`) for all lanes.
struct StageL<const L: usize> {
    thrust: Lanes<L>,
    torque: V3<L>,
    r_f: V3<L>,
    r_fz: Lanes<L>,
    n_hat: V3<L>,
    tau_eq: V3<L>,
    u_eq: Lanes<L>,
    /// The stage's finiteness sums: the state's (the scalar test), the torque's and the thrust.
    /// Their total is finite exactly when no check of the stage fails (a non-finite term makes
    /// it non-finite, and finite terms cannot sum to NaN); only then are the checks skipped.
    checks: (Lanes<L>, Lanes<L>, Lanes<L>),
}

/// The input-only terms of a tick (the scalar `OfbPrepared`), per lane; `sigma` is shared.
struct PreparedL<const L: usize> {
    e_q: QuatL<L>,
    barrier: V3<L>,
    sigma: SVector<f64, NN_HIDDEN>,
    /// `T σ` of (38) (the same at every stage of a tick).
    t_sigma: [Lanes<L>; NN_HIDDEN],
    e_z: Lanes<L>,
    tilt: Lanes<L>,
}

/// Whether two controllers can share a batch: the switching kinds, `nn_enabled` and `V̄`
/// are shared; everything else may differ per lane.
pub fn compatible(a: &Xian2015Ofb<f64>, b: &Xian2015Ofb<f64>) -> Result<(), BatchError> {
    let (a, b) = (a.params(), b.params());
    if kind(&a.attitude_switch).0 != kind(&b.attitude_switch).0 {
        return Err(BatchError::Differ("controller.attitude_switch"));
    }
    if kind(&a.altitude_switch).0 != kind(&b.altitude_switch).0 {
        return Err(BatchError::Differ("controller.altitude_switch"));
    }
    if a.nn_enabled != b.nn_enabled {
        return Err(BatchError::Differ("controller.nn_enabled"));
    }
    if a.vbar != b.vbar {
        return Err(BatchError::Differ("controller.vbar"));
    }
    Ok(())
}

/// `L` copies of the paper's controller, ticking together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbBatch<const L: usize> {
    lane0: Xian2015Params<f64>,
    p: ParamsL<L>,
    att: SwitchKind,
    alt: SwitchKind,
}

impl<const L: usize> OfbBatch<L> {
    /// Gathers `L` validated controllers that are pairwise [`compatible`].
    pub fn new(c: &[Xian2015Ofb<f64>; L]) -> Result<Self, BatchError> {
        for ci in c {
            compatible(&c[0], ci)?;
        }
        let p0 = *c[0].params();
        let (att, alt) = (kind(&p0.attitude_switch).0, kind(&p0.altitude_switch).0);
        let g = |f: &dyn Fn(&Xian2015Params<f64>) -> f64| Lanes::from_fn(|l| f(c[l].params()));
        Ok(Self {
            lane0: p0,
            p: ParamsL {
                k1: V3::from_fn(|l| c[l].params().k1.into()),
                k2p1: g(&|p| p.k2 + 1.0),
                k1z: g(&|p| p.k1z_n),
                k2zp1: g(&|p| p.k2z + 1.0),
                gain: core::array::from_fn(|i| g(&|p| p.nn_update_gain[i])),
                eps1: g(&|p| p.eps1),
                eps2: g(&|p| p.eps2),
                gravity_ff: g(&|p| p.gravity_ff_n),
                att_phi: g(&|p| kind(&p.attitude_switch).1),
                alt_phi: g(&|p| kind(&p.altitude_switch).1),
                guards: core::array::from_fn(|l| c[l].params().guards),
            },
            att,
            alt,
        })
    }

    /// The scalar `prepare`: input guards, `e_q`, barrier, σ, `e_z`, tilt.
    #[inline(always)]
    fn prepare(
        &self,
        m: &MeasL<L>,
        r: &TrackingReference<f64>,
        err: &mut [Option<ControlError>; L],
    ) -> PreparedL<L> {
        let ok_in = (m.q.w + m.q.v.sum() + m.z_m).finite();
        let ref_err = check_reference(r).err();
        let e_q = attitude_error(&m.q, &r.q_d);
        let one_minus_s = e_q.w * e_q.w; // 1 − e_vᵀe_v (9)
        let tilt = m.q.tilt_factor();
        for l in 0..L {
            if err[l].is_some() {
                continue;
            }
            let g = &self.p.guards[l];
            err[l] = if !ok_in[l] {
                Some(ControlError::NonFinite {
                    term: Term::Measurement,
                })
            } else {
                ref_err.or_else(|| {
                    g.check_e0(e_q.w.0[l])
                        .and_then(|()| g.check_tilt(tilt.0[l]))
                        .err()
                })
            };
        }
        let sigma = if self.lane0.nn_enabled {
            nn::hidden(
                &self.lane0.vbar,
                &nn::input(&r.q_d, &r.omega_d_rad_s, &r.omega_d_dot_rad_s2),
            )
        } else {
            SVector::zeros()
        };
        let d = one_minus_s * one_minus_s;
        let mut t_sigma = [Lanes::zero(); NN_HIDDEN];
        for i in 0..NN_HIDDEN {
            t_sigma[i] = sigma[i] * self.p.gain[i];
        }
        PreparedL {
            e_q,
            barrier: e_q.v.map(|v| v / d), // e_v/(1 − e_vᵀe_v)²
            sigma,
            t_sigma,
            e_z: Lanes::splat(r.z_d_m) - m.z_m,
            tilt,
        }
    }

    /// The scalar `eval_prepared` for all lanes, (29), (36)–(39), (23), (70), (79), (67).
    #[inline(always)]
    fn eval(
        &self,
        x: &OfbStateL<L>,
        pre: &PreparedL<L>,
        hold: &[Lanes<L>; 4],
        d: &mut OfbStateL<L>,
    ) -> StageL<L> {
        let p = &self.p;
        let (e0, e_v, barrier, e_z, tilt) = (pre.e_q.w, pre.e_q.v, pre.barrier, pre.e_z, pre.tilt);
        let state_sum = x.finiteness_sum();

        // ---- attitude: filter (29) with R1 ----
        let k2p1 = p.k2p1;
        let r_f = x.p - e_v.scale(k2p1);
        let e_f_dot = r_f - x.e_f;
        let p_dot = -r_f - (e_v + r_f).scale(k2p1) - x.e_f + barrier;

        // ---- NN (36)–(38), R4–R8 ----
        let xi1 = (e_v - x.xi2).scale(p.eps2);
        let n_hat = if self.lane0.nn_enabled {
            // n̂ = Ŵᵀσ with nalgebra's dot order for length 10 (eight accumulators, then the tail).
            let s = &pre.sigma;
            // nalgebra starts each accumulator at +0; `0 + p` differs from `p` only in the sign
            // of a zero, which the following `res = +0 + …` erases, so the `0 +` is left out.
            let col = |j: usize| {
                let w = &x.w_hat[j];
                let acc = |k: usize| w[k] * s[k];
                let mut res = Lanes::zero();
                res = res + (acc(0) + acc(4));
                res = res + (acc(1) + acc(5));
                res = res + (acc(2) + acc(6));
                res = res + (acc(3) + acc(7));
                res = res + w[8] * s[8];
                res + w[9] * s[9]
            };
            let n_hat = V3 {
                x: col(0),
                y: col(1),
                z: col(2),
            };
            // Ŵ̇ = −ε1Ŵ + T σ sat(e_v + ξ1)ᵀ (38), element (i, j) = left_i·right_j − Ŵ_ij·ε1.
            let right = (e_v + xi1).map(|v| v.map(sat));
            let left = &pre.t_sigma;
            for (j, col) in d.w_hat.iter_mut().enumerate() {
                let rj = right.get(j);
                for i in 0..NN_HIDDEN {
                    col[i] = left[i] * rj - x.w_hat[j][i] * p.eps1;
                }
            }
            n_hat
        } else {
            d.w_hat = [[Lanes::zero(); NN_HIDDEN]; 3];
            V3::zero()
        };

        // ---- law (39) and torque (23) ----
        let s_att = e_v + x.e_f;
        let sw = V3 {
            x: switch(self.att, p.att_phi, s_att.x, hold[0]),
            y: switch(self.att, p.att_phi, s_att.y, hold[1]),
            z: switch(self.att, p.att_phi, s_att.z, hold[2]),
        };
        let tau_eq = -p.k1.component_mul(sw) + r_f.scale(k2p1) - n_hat - barrier;
        let torque = (tau_eq.scale(e0) - e_v.cross(&tau_eq)).scale_by(2.0);

        // ---- altitude: filter (70), law (79), thrust (67) ----
        let k2zp1 = p.k2zp1;
        let r_fz = x.p_z - k2zp1 * e_z;
        let e_fz_dot = r_fz - x.e_fz;
        let p_z_dot = -r_fz - k2zp1 * (e_z + r_fz) + e_z - x.e_fz;
        let sw_z = switch(self.alt, p.alt_phi, e_z + x.e_fz, hold[3]);
        let u_eq = p.k1z * sw_z - k2zp1 * r_fz + e_z + p.gravity_ff;
        let thrust = u_eq / tilt;

        let torque_sum = torque.x + torque.y + torque.z;
        d.e_f = e_f_dot;
        d.p = p_dot;
        d.xi2 = xi1;
        d.e_fz = e_fz_dot;
        d.p_z = p_z_dot;
        StageL {
            thrust,
            torque,
            r_f,
            r_fz,
            n_hat,
            tau_eq,
            u_eq,
            checks: (state_sum, torque_sum, thrust),
        }
    }

    /// The scalar checks of one stage, in their order, for the lanes where they fail.
    #[inline(always)]
    fn stage_errors(st: &StageL<L>, err: &mut [Option<ControlError>; L]) {
        let (a, b, c) = st.checks;
        let total = a + b + c;
        if total.finite().iter().all(|f| *f) {
            return;
        }
        for l in 0..L {
            if err[l].is_some() {
                continue;
            }
            err[l] = if !a.0[l].is_finite() {
                Some(ControlError::NonFinite { term: Term::State })
            } else if !st.torque.lane(l).iter().all(|v| v.is_finite()) {
                Some(ControlError::NonFinite { term: Term::Torque })
            } else if !c.0[l].is_finite() {
                Some(ControlError::NonFinite { term: Term::Thrust })
            } else {
                None
            };
        }
    }

    /// One tick of period `dt_s` for every lane ([`crate::Sampled::step`] per lane): the command
    /// of the current state with the measurement held, then one RK4 step of the state. Lanes
    /// in `dead` are computed but neither reported nor advanced.
    #[inline(always)]
    pub fn tick(
        &self,
        x: &mut OfbStateL<L>,
        m: &MeasL<L>,
        r: &TrackingReference<f64>,
        dt_s: f64,
        dead: &Mask<L>,
    ) -> TickL<L> {
        let mut err: [Option<ControlError>; L] = [None; L];
        let pre = self.prepare(m, r, &mut err);
        let s_att = pre.e_q.v + x.e_f;
        let hold = [
            s_att.x.map(sgn),
            s_att.y.map(sgn),
            s_att.z.map(sgn),
            (pre.e_z + x.e_fz).map(sgn),
        ];
        // RK4 of the state with the input held (the scalar `rk4_step`, in place); stage errors
        // in the scalar order.
        let mut d = *x; // k1, then each stage's derivative
        let e1 = self.eval(x, &pre, &hold, &mut d);
        Self::stage_errors(&e1, &mut err);
        let mut next = *x;
        let Ok(()) = rk4_step_in_place(
            x,
            dt_s,
            &mut d,
            &mut next,
            #[inline(always)]
            |_, xs, d| {
                Self::stage_errors(&self.eval(xs, &pre, &hold, d), &mut err);
                Ok::<(), Infallible>(())
            },
        );
        let mut advance = [false; L];
        let mut error = [None; L];
        for l in 0..L {
            advance[l] = err[l].is_none() && !dead[l];
            if !dead[l] {
                error[l] = err[l];
            }
        }
        if advance.iter().all(|a| *a) {
            *x = next;
        } else {
            x.keep(&advance, &next);
        }
        TickL {
            thrust_n: e1.thrust,
            torque_nm: e1.torque,
            e_q: pre.e_q,
            e_z_m: pre.e_z,
            r_f: e1.r_f,
            r_fz: e1.r_fz,
            n_hat: e1.n_hat,
            tau_eq: e1.tau_eq,
            u_eq_n: e1.u_eq,
            tilt: pre.tilt,
            hold,
            error,
        }
    }
}
