//! The output-feedback controller of Xian et al.: attitude (29), (36)–(39), (23) and altitude
//! (70), (79), (67), with the errata resolutions R1, R4–R8 (see `docs/paper-notes.md`).

pub mod nn;
pub mod params;

use nalgebra::{SMatrix, SVector, Vector3};

pub use params::{AttitudeFilterInit, Guards, NN_HIDDEN, NN_INPUTS, Xian2015Params};

use crate::controller::{Command, Controller, Eval, RunnerGuards};
use crate::error::{ControlError, ParamError, Term};
use crate::ode::OdeState;
use crate::quat::{Quat, attitude_error};
use crate::scalar::{Real, c, sgn};

/// What the paper measures (Section 3.4, 4.1): attitude and altitude. There is deliberately no
/// angular-rate or vertical-speed field: an output-feedback law cannot read velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputMeasurement<T> {
    /// Measured attitude `q` (unit, scalar first).
    pub q: Quat<T>,
    /// Measured altitude `z` (m, up).
    pub z_m: T,
}

/// The reference the controller tracks: `q_d` of (7) and its rates, `z_d` of (90).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingReference<T> {
    pub q_d: Quat<T>,
    pub omega_d_rad_s: Vector3<T>,
    pub omega_d_dot_rad_s2: Vector3<T>,
    pub z_d_m: T,
}

/// The controller's input: measurement and reference, nothing else.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbInput<T> {
    pub meas: OutputMeasurement<T>,
    pub reference: TrackingReference<T>,
}

/// Dynamic state of the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbState<T: Real> {
    /// `e_f` of (29).
    pub e_f: Vector3<T>,
    /// `p` of (29).
    pub p: Vector3<T>,
    /// `ξ2` of (38)/R7.
    pub xi2: Vector3<T>,
    /// `Ŵ` of (37), 10×3.
    pub w_hat: SMatrix<T, NN_HIDDEN, 3>,
    /// `e_fz` of (70).
    pub e_fz: T,
    /// `p_z` of (70).
    pub p_z: T,
}

impl<T: Real> OdeState<T> for OfbState<T> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            e_f: self.e_f + d.e_f * k,
            p: self.p + d.p * k,
            xi2: self.xi2 + d.xi2 * k,
            w_hat: self.w_hat + d.w_hat * k,
            e_fz: self.e_fz + d.e_fz * k,
            p_z: self.p_z + d.p_z * k,
        }
    }
}

impl<T: Real> OfbState<T> {
    /// All components zero.
    pub fn zeros() -> Self {
        Self {
            e_f: Vector3::zeros(),
            p: Vector3::zeros(),
            xi2: Vector3::zeros(),
            w_hat: SMatrix::zeros(),
            e_fz: T::zero(),
            p_z: T::zero(),
        }
    }

    /// All components finite. A NaN or infinity anywhere makes the sum non-finite (so does a sum
    /// beyond ~1e308, which is no valid state either): one pass of additions instead of 41 tests.
    #[inline]
    fn is_finite(&self) -> bool {
        (self.e_f.sum() + self.p.sum() + self.xi2.sum() + self.w_hat.sum() + self.e_fz + self.p_z)
            .is_finite()
    }
}

/// The discontinuous terms held over one integration step: `sgn(e_v + e_f)` of (39) and
/// `sgn(e_z + e_fz)` of (79). With a continuous [`Switching`](crate::Switching) the law uses
/// the stage's own surface value instead; the held signs still count switchings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchHold<T> {
    pub attitude: Vector3<T>,
    pub altitude: T,
}

/// Intermediate signals of one evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbDiag<T> {
    /// `e_q` of (8).
    pub e_q: Quat<T>,
    /// `e_z = z_d − z` of (69) (m).
    pub e_z_m: T,
    /// `r_f = p − (k2+1) e_v` of (29).
    pub r_f: Vector3<T>,
    /// `r_fz = p_z − (k2z+1) e_z` of (70).
    pub r_fz: T,
    /// NN output `n̂` of (37).
    pub n_hat: Vector3<T>,
    /// `τ_eq` of (39).
    pub tau_eq: Vector3<T>,
    /// `u_eq` of (79) (N), feed-forward included.
    pub u_eq_n: T,
    /// `cos θ cos φ` of (67).
    pub tilt: T,
}

/// The terms of one evaluation that depend on the input alone (error quaternion, barrier, NN
/// hidden layer, altitude error, tilt factor): computed once per tick when the input is held.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbPrepared<T: Real> {
    e_q: Quat<T>,
    barrier: Vector3<T>,
    sigma: SVector<T, NN_HIDDEN>,
    e_z: T,
    tilt: T,
}

/// The paper's controller (validated parameters; construct with [`Xian2015Ofb::new`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Xian2015Ofb<T: Real> {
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

    pub fn params(&self) -> &Xian2015Params<T> {
        &self.params
    }

    /// `e_q` with the barrier guard: `1 − e_vᵀe_v = e0²` by (9), computed as `e0²` (accurate
    /// near e0 = 1 and exact at the guard).
    #[inline]
    fn error(&self, input: &OfbInput<T>) -> Result<Quat<T>, ControlError> {
        let e_q = attitude_error(&input.meas.q, &input.reference.q_d);
        self.params.guards.check_e0(e_q.w)?;
        Ok(e_q)
    }

    fn check_input(input: &OfbInput<T>) -> Result<(), ControlError> {
        let m = &input.meas;
        if !(m.q.w + m.q.v.sum() + m.z_m).is_finite() {
            return Err(ControlError::NonFinite {
                term: Term::Measurement,
            });
        }
        check_reference(&input.reference)
    }
}

/// The reference is finite (one sum of its components).
#[inline]
pub(crate) fn check_reference<T: Real>(r: &TrackingReference<T>) -> Result<(), ControlError> {
    let ok =
        (r.q_d.w + r.q_d.v.sum() + r.omega_d_rad_s.sum() + r.omega_d_dot_rad_s2.sum() + r.z_d_m)
            .is_finite();
    if ok {
        Ok(())
    } else {
        Err(ControlError::NonFinite {
            term: Term::Reference,
        })
    }
}

impl<T: Real> Controller<T> for Xian2015Ofb<T> {
    type Input = OfbInput<T>;
    type State = OfbState<T>;
    type Hold = SwitchHold<T>;
    type Diag = OfbDiag<T>;
    type Prepared = OfbPrepared<T>;

    /// The barrier terms of (29)/(39) are singular at e0 = 0, and V1 (R2) is infinite there: a
    /// step (or a sampled tick) that carries e0 across zero without landing in the
    /// `|e0| < e0_min` band has crossed the barrier, and the analysis no longer holds.
    fn runner_guards(&self) -> RunnerGuards {
        RunnerGuards {
            e0_sign_flip: Some(crate::error::AttitudeSingularity::Barrier),
        }
    }

    fn initial_state(&self, input: &OfbInput<T>) -> Result<OfbState<T>, ControlError> {
        Self::check_input(input)?;
        let p = &self.params;
        let e_v = self.error(input)?.v;
        let e_z = input.reference.z_d_m - input.meas.z_m;
        Ok(OfbState {
            e_f: Vector3::zeros(),
            p: match p.attitude_filter_init {
                AttitudeFilterInit::PZero => Vector3::zeros(),
                AttitudeFilterInit::RfZero => e_v * (p.k2 + T::one()),
            },
            xi2: e_v,                      // R7
            w_hat: SMatrix::zeros(),       // R8
            e_fz: T::zero(),               // (70)
            p_z: (p.k2z + T::one()) * e_z, // (70): r_fz(0) = 0
        })
    }

    #[inline]
    fn hold(&self, x: &OfbState<T>, pre: &OfbPrepared<T>) -> SwitchHold<T> {
        SwitchHold {
            attitude: (pre.e_q.v + x.e_f).map(sgn),
            altitude: sgn(pre.e_z + x.e_fz),
        }
    }

    #[inline]
    fn prepare(&self, input: &OfbInput<T>) -> Result<OfbPrepared<T>, ControlError> {
        Self::check_input(input)?;
        let p = &self.params;
        let r = &input.reference;
        let e_q = self.error(input)?;
        let one_minus_s = e_q.w * e_q.w; // 1 − e_vᵀe_v (9)
        let tilt = input.meas.q.tilt_factor();
        p.guards.check_tilt(tilt)?;
        let sigma = if p.nn_enabled {
            nn::hidden(
                &p.vbar,
                &nn::input(&r.q_d, &r.omega_d_rad_s, &r.omega_d_dot_rad_s2),
            )
        } else {
            SVector::zeros()
        };
        Ok(OfbPrepared {
            e_q,
            barrier: e_q.v / (one_minus_s * one_minus_s), // e_v/(1 − e_vᵀe_v)²
            sigma,
            e_z: r.z_d_m - input.meas.z_m,
            tilt,
        })
    }

    #[inline]
    fn eval_prepared(
        &self,
        x: &OfbState<T>,
        pre: &OfbPrepared<T>,
        hold: &SwitchHold<T>,
    ) -> Result<Eval<T, OfbState<T>, OfbDiag<T>>, ControlError> {
        if !x.is_finite() {
            return Err(ControlError::NonFinite { term: Term::State });
        }
        let p = &self.params;
        let one = T::one();
        let (e_q, barrier, e_z, tilt) = (pre.e_q, pre.barrier, pre.e_z, pre.tilt);
        let (e0, e_v) = (e_q.w, e_q.v);

        // ---- attitude: filter (29) with R1 ----
        let k2p1 = p.k2 + one;
        let r_f = x.p - e_v * k2p1;
        let e_f_dot = r_f - x.e_f;
        let p_dot = -r_f - (e_v + r_f) * k2p1 - x.e_f + barrier;

        // ---- NN (36)–(38), R4–R8 ----
        let xi1 = (e_v - x.xi2) * p.eps2; // ξ1 = ξ̇2
        let (n_hat, w_hat_dot) = if p.nn_enabled {
            (
                x.w_hat.tr_mul(&pre.sigma),
                nn::weight_rate(
                    &x.w_hat,
                    &pre.sigma,
                    &p.nn_update_gain,
                    p.eps1,
                    &(e_v + xi1),
                ),
            )
        } else {
            (Vector3::zeros(), SMatrix::zeros())
        };

        // ---- law (39) and torque (23): τ = 2 B_evᵀ τ_eq = 2(e0 τ_eq − e_v × τ_eq) ----
        let s_att = e_v + x.e_f;
        let sw = Vector3::from_fn(|i, _| p.attitude_switch.apply(s_att[i], hold.attitude[i]));
        let tau_eq = -p.k1.component_mul(&sw) + r_f * k2p1 - n_hat - barrier;
        let torque = (tau_eq * e0 - e_v.cross(&tau_eq)) * c::<T>(2.0);

        // ---- altitude: filter (70), law (79), thrust (67) ----
        let k2zp1 = p.k2z + one;
        let r_fz = x.p_z - k2zp1 * e_z;
        let e_fz_dot = r_fz - x.e_fz;
        let p_z_dot = -r_fz - k2zp1 * (e_z + r_fz) + e_z - x.e_fz;
        let sw_z = p.altitude_switch.apply(e_z + x.e_fz, hold.altitude);
        let u_eq = p.k1z_n * sw_z - k2zp1 * r_fz + e_z + p.gravity_ff_n;
        let thrust = u_eq / tilt;

        if !torque.iter().all(|v| v.is_finite()) {
            return Err(ControlError::NonFinite { term: Term::Torque });
        }
        if !thrust.is_finite() {
            return Err(ControlError::NonFinite { term: Term::Thrust });
        }
        Ok(Eval {
            command: Command {
                thrust_n: thrust,
                torque_nm: torque,
            },
            derivative: OfbState {
                e_f: e_f_dot,
                p: p_dot,
                xi2: xi1,
                w_hat: w_hat_dot,
                e_fz: e_fz_dot,
                p_z: p_z_dot,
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
        })
    }
}
