//! The output-feedback controller of Xian et al.: attitude (29), (36)–(39), (23) and altitude
//! (70), (79), (67), with the errata resolutions R1, R4–R8 (see `docs/paper-notes.md`).
//!
//! The law is written once, over the lane scalar ([`Lane`]): the [`LaneLaw`] of
//! [`Xian2015Params`] (`prepare`: the input-only terms and their guard mask; `stage`: one
//! evaluation, its derivative and its checks). The scalar [`crate::Controller`] of
//! [`Xian2015Ofb`] (its [`KernelLaw`]) runs it at width 1 and turns a failed mask into the first [`ControlError`] in the order of
//! the checks; [`crate::batch::OfbBatch`] runs it at `F64x4`/`F32x8`, one run per lane.
//!
//! A sampled tick ([`LaneLaw::held_tick`], [`crate::Sampled::step`]) holds the input, so `σ` of
//! (37) is constant over its RK4 step and (38) is linear in `Ŵ`: the tick carries `Ŵ` in the
//! closed form [`nn::TickWeights`] (`a Ŵ0 + Tσ bᵀ`, 4 numbers per stage instead of 30) through
//! the same stage code, and forms the matrix once at the end. The continuous loop, whose `σ`
//! changes from stage to stage, integrates the matrix itself.

pub mod nn;
pub mod params;
mod signals;
pub mod vbar;

use nalgebra::{SMatrix, SVector, Vector3};

use nn::{TickWeights, Weights};

pub use params::{AttitudeFilterInit, Guards, NN_HIDDEN, NN_INPUTS, Xian2015Params};
pub use signals::{OfbDiag, OfbInput, OfbPrepared, OfbState, SwitchHold, TrackingReference};
pub use vbar::{XIAN2015_VBAR, XIAN2015_VBAR_F32};

use crate::controller::{Command, KernelLaw, LaneLaw, LaneStage, LaneState, RunnerGuards};
use crate::error::{ControlError, ParamError};
use crate::ode::rk4_step_in_place;
use crate::quat::attitude_error;
use crate::scalar::{Lane, Mask, Real, all, c, finite, sgn, v3};
use core::convert::Infallible;

pub use crate::measurement::OutputMeasurement;

impl<S: Lane> Xian2015Params<S> {
    /// The NN hidden layer `σ(V̄ᵀχ)` of (36)–(37) at the reference (zero with the NN disabled).
    #[inline(always)]
    pub fn hidden(&self, r: &TrackingReference<S>) -> SVector<S, NN_HIDDEN> {
        if self.nn_enabled {
            nn::hidden(
                &self.vbar,
                &nn::input(&r.q_d, &r.omega_d_rad_s, &r.omega_d_dot_rad_s2),
            )
        } else {
            SVector::zeros()
        }
    }

    /// [`LaneLaw::prepare`] with `σ` of (37) given (see [`hidden`](Self::hidden); a lane batch
    /// computes it once for the shared reference).
    #[inline(always)]
    pub fn prepare_with(
        &self,
        input: &OfbInput<S>,
        sigma: SVector<S, NN_HIDDEN>,
    ) -> (OfbPrepared<S>, Mask<S>) {
        let (m, r, g) = (&input.meas, &input.reference, &self.guards);
        let meas = m.q.w + m.q.v.sum() + m.z_m;
        let refs =
            r.q_d.w + r.q_d.v.sum() + r.omega_d_rad_s.sum() + r.omega_d_dot_rad_s2.sum() + r.z_d_m;
        let e_q = attitude_error(&m.q, &r.q_d);
        let one_minus_s = e_q.w * e_q.w; // 1 − e_vᵀe_v (9)
        let tilt = m.q.tilt_factor();
        // The guards of `lane_error` as one mask, each the exact negation of its scalar test
        // (`|e0| < e0_min`, `tilt < tilt_min`), so the mask and the errors agree for any value.
        let ok = finite(meas)
            & finite(refs)
            & finite(e_q.w)
            & !e_q.w.simd_abs().simd_lt(g.e0_min)
            & finite(tilt)
            & !tilt.simd_lt(g.tilt_min);
        let pre = OfbPrepared {
            e_q,
            barrier: e_q.v / (one_minus_s * one_minus_s), // e_v/(1 − e_vᵀe_v)²
            sigma,
            t_sigma: sigma.component_mul(&self.nn_update_gain),
            e_z: r.z_d_m - m.z_m,
            tilt,
            sums: (meas, refs),
            ok: all(ok),
        };
        (pre, ok)
    }
}

/// The paper's law over the lane scalar: the scalar [`Xian2015Ofb`] runs it at width 1, the
/// lock-step [`crate::batch::OfbBatch`] at `F64x4`/`F32x8`.
impl<S: Lane> LaneLaw<S> for Xian2015Params<S> {
    type Input = OfbInput<S>;
    type State = OfbState<S>;
    type Hold = SwitchHold<S>;
    type Diag = OfbDiag<S>;
    type Prepared = OfbPrepared<S>;

    #[inline(always)]
    fn prepare(&self, input: &OfbInput<S>) -> (OfbPrepared<S>, Mask<S>) {
        self.prepare_with(input, self.hidden(&input.reference))
    }

    #[inline]
    fn prepare_error(&self, pre: &OfbPrepared<S>, l: usize) -> Option<ControlError> {
        pre.lane_error(&self.guards, l)
    }

    /// The held signs at the start of a step.
    #[inline(always)]
    fn hold(&self, x: &OfbState<S>, pre: &OfbPrepared<S>) -> SwitchHold<S> {
        SwitchHold {
            attitude: v3(|i| sgn(pre.e_q.v[i] + x.e_f[i])),
            altitude: sgn(pre.e_z + x.e_fz),
        }
    }

    /// One evaluation of the law at state `x`: (29), (36)–(39), (23), (70), (79), (67).
    #[inline(always)]
    fn stage(
        &self,
        x: &OfbState<S>,
        pre: &OfbPrepared<S>,
        hold: &SwitchHold<S>,
        d: &mut OfbState<S>,
    ) -> LaneStage<S, OfbDiag<S>> {
        self.stage_in(x, pre, hold, &(), d)
    }

    /// The sampled tick with `Ŵ` in the tick's closed form [`TickWeights`] (see the module
    /// docs): the same evaluations as [`stage`](LaneLaw::stage) and the same RK4 step as the
    /// default, with 4 numbers per stage for the 30 weights; the matrix formed once at the end.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn held_tick(
        &self,
        x: &OfbState<S>,
        pre: &OfbPrepared<S>,
        hold: &SwitchHold<S>,
        h: S,
        _: &mut OfbState<S>,
        _: &mut OfbState<S>,
        next: &mut OfbState<S>,
        mut seen: impl FnMut(&LaneStage<S, OfbDiag<S>>),
    ) -> LaneStage<S, OfbDiag<S>> {
        let (w, basis) = TickWeights::start(&x.w_hat, &pre.sigma, &pre.t_sigma);
        let x0 = OfbState {
            e_f: x.e_f,
            p: x.p,
            xi2: x.xi2,
            w_hat: w,
            e_fz: x.e_fz,
            p_z: x.p_z,
        };
        let (mut d, mut xs, mut end) = (x0, x0, x0);
        let e1 = self.stage_in(&x0, pre, hold, &basis, &mut d);
        seen(&e1);
        let Ok(()) = rk4_step_in_place(
            &x0,
            h,
            &mut d,
            &mut xs,
            &mut end,
            #[inline(always)]
            |_, xs, d| {
                seen(&self.stage_in(xs, pre, hold, &basis, d));
                Ok::<(), Infallible>(())
            },
        );
        *next = OfbState {
            e_f: end.e_f,
            p: end.p,
            xi2: end.xi2,
            w_hat: end.w_hat.matrix(&x.w_hat, &pre.t_sigma),
            e_fz: end.e_fz,
            p_z: end.p_z,
        };
        e1
    }
}

impl<S: Lane> Xian2015Params<S> {
    /// One evaluation of the law at state `x`, its weights held in the form `W` (relative to
    /// `basis`): (29), (36)–(39), (23), (70), (79), (67).
    #[inline(always)]
    fn stage_in<W: Weights<S>>(
        &self,
        x: &OfbState<S, W>,
        pre: &OfbPrepared<S>,
        hold: &SwitchHold<S>,
        basis: &W::Basis,
        d: &mut OfbState<S, W>,
    ) -> LaneStage<S, OfbDiag<S>> {
        let one = S::one();
        let (e_q, barrier, e_z, tilt) = (pre.e_q, pre.barrier, pre.e_z, pre.tilt);
        let (e0, e_v) = (e_q.w, e_q.v);

        // ---- attitude: filter (29) with R1 ----
        let k2p1 = self.k2 + one;
        let r_f = x.p - e_v * k2p1;
        d.e_f = r_f - x.e_f;
        d.p = -r_f - (e_v + r_f) * k2p1 - x.e_f + barrier;

        // ---- NN (36)–(38), R4–R8 ----
        let xi1 = (e_v - x.xi2) * self.eps2; // ξ1 = ξ̇2
        d.xi2 = xi1;
        let n_hat = if self.nn_enabled {
            let (w, sigma) = (&x.w_hat, &pre.sigma);
            w.rate_into(&mut d.w_hat, basis, &pre.t_sigma, self.eps1, &(e_v + xi1));
            w.output(basis, sigma)
        } else {
            d.w_hat = W::zero();
            Vector3::zeros()
        };

        // ---- law (39) and torque (23): τ = 2 B_evᵀ τ_eq = 2(e0 τ_eq − e_v × τ_eq) ----
        let s_att = e_v + x.e_f;
        // An outlined closure here is called from the lock-step engine's AVX2 loop without AVX2.
        let sw = v3(
            #[inline(always)]
            |i| self.attitude_switch.apply(s_att[i], hold.attitude[i]),
        );
        let tau_eq = -self.k1.component_mul(&sw) + r_f * k2p1 - n_hat - barrier;
        // With the similarity scale S (1 on the paper's vehicle: `x·1 = x`, the same bits).
        let torque = ((tau_eq * e0 - crate::quat::cross(&e_v, &tau_eq)) * c::<S>(2.0))
            .component_mul(&self.torque_scale);

        // ---- altitude: filter (70), law (79), thrust (67) ----
        let k2zp1 = self.k2z + one;
        let r_fz = x.p_z - k2zp1 * e_z;
        d.e_fz = r_fz - x.e_fz;
        d.p_z = -r_fz - k2zp1 * (e_z + r_fz) + e_z - x.e_fz;
        let sw_z = self.altitude_switch.apply(e_z + x.e_fz, hold.altitude);
        // The feedback part scaled by r = m/m_paper (1: the same bits), the feed-forward physical.
        let u_eq = (self.k1z_n * sw_z - k2zp1 * r_fz + e_z) * self.force_scale + self.gravity_ff_n;

        LaneStage {
            command: Command {
                thrust_n: u_eq / tilt,
                torque_nm: torque,
            },
            diag: OfbDiag {
                e_q,
                e_z_m: e_z,
                r_f,
                r_fz,
                n_hat,
                tau_eq,
                u_eq_n: u_eq,
                tilt,
            },
            state_sum: x.finiteness_sum(basis),
        }
    }
}

/// Lane `l` of the paper's law's state (its `map`, written out for the per-tick read).
impl<S: Lane> crate::controller::PerLane<S> for OfbState<S> {
    type Scalar = OfbState<S::Element>;
    #[inline(always)]
    fn lane(&self, l: usize) -> Self::Scalar {
        self.map(|x| crate::scalar::lane(x, l))
    }
}

impl<S: Lane> LaneState<S> for OfbState<S> {
    #[inline(always)]
    fn select(&self, m: Mask<S>, other: &Self) -> Self {
        self.zip_map(other, |a, b| a.select(m, b))
    }
    fn splat(x: &OfbState<S::Element>) -> Self {
        x.map(S::splat)
    }
}

/// The paper's controller (validated parameters; construct with [`Xian2015Ofb::new`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Xian2015Ofb<T> {
    params: Xian2015Params<T>,
}

impl<T: Real> Xian2015Ofb<T> {
    /// The law with validated gains (the error names the first bad field). Wrap it in
    /// [`crate::Sampled`] to run it as a discrete-time controller: one call per tick, measuring q
    /// and z only.
    ///
    /// ```
    /// use quadctl_core::nalgebra::{SMatrix, Vector3};
    /// use quadctl_core::ofb::{OfbInput, OutputMeasurement, TrackingReference, Xian2015Ofb, Xian2015Params};
    /// use quadctl_core::{Quat, Sampled};
    ///
    /// let vbar = SMatrix::from_fn(|i, k| ((i + 2 * k) % 5) as f32 / 5.0 - 0.4);
    /// let mut ctl = Sampled::new(Xian2015Ofb::new(Xian2015Params::<f32>::paper(vbar))?);
    /// let input = OfbInput {
    ///     meas: OutputMeasurement { q: Quat::from_axis_angle(&Vector3::x(), 0.1), z_m: 0.6 },
    ///     reference: TrackingReference {
    ///         q_d: Quat::identity(),
    ///         omega_d_rad_s: Vector3::zeros(),
    ///         omega_d_dot_rad_s2: Vector3::zeros(),
    ///         z_d_m: 1.0,
    ///     },
    /// };
    /// let cmd = ctl.step(&input, 2e-3).expect("inside the law's domain").command;
    /// assert!(cmd.thrust_n.is_finite() && cmd.torque_nm.x < 0.0); // rolls back towards q_d
    ///
    /// let mut bad = Xian2015Params::<f32>::paper(vbar);
    /// bad.k2 = -1.0;
    /// assert!(Xian2015Ofb::new(bad).is_err());
    /// # Ok::<(), quadctl_core::ParamError>(())
    /// ```
    pub fn new(params: Xian2015Params<T>) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The validated parameters.
    pub fn params(&self) -> &Xian2015Params<T> {
        &self.params
    }

    /// The parameters, for a caller in this crate that keeps them valid.
    pub(crate) fn params_mut(&mut self) -> &mut Xian2015Params<T> {
        &mut self.params
    }
}

impl<T: Real> KernelLaw<T> for Xian2015Ofb<T> {
    type Kernel = Xian2015Params<T>;
    type Diag = OfbDiag<T>;

    fn kernel(&self) -> &Xian2015Params<T> {
        &self.params
    }

    fn diag(d: &OfbDiag<T>) -> OfbDiag<T> {
        *d
    }

    /// The barrier terms of (29)/(39) are singular at e0 = 0, and V1 (R2) is infinite there: a
    /// step (or a sampled tick) that carries e0 across zero without landing in the
    /// `|e0| < e0_min` band has crossed the barrier, and the analysis no longer holds.
    fn declared_guards(&self) -> RunnerGuards {
        RunnerGuards {
            e0_sign_flip: Some(crate::error::AttitudeSingularity::Barrier),
        }
    }

    fn initial(&self, input: &OfbInput<T>) -> Result<OfbState<T>, ControlError> {
        let p = &self.params;
        // The input guards but the tilt guard, which the first tick applies.
        let (pre, _) = p.prepare_with(input, SVector::zeros());
        match pre.lane_error(&p.guards, 0) {
            None | Some(ControlError::TiltSingular { .. }) => {}
            Some(e) => return Err(e),
        }
        let e_v = pre.e_q.v;
        Ok(OfbState {
            e_f: Vector3::zeros(),
            p: match p.attitude_filter_init {
                AttitudeFilterInit::PZero => Vector3::zeros(),
                AttitudeFilterInit::RfZero => e_v * (p.k2 + T::one()),
            },
            xi2: e_v,                          // R7
            w_hat: SMatrix::zeros(),           // R8
            e_fz: T::zero(),                   // (70)
            p_z: (p.k2z + T::one()) * pre.e_z, // (70): r_fz(0) = 0
        })
    }
}
