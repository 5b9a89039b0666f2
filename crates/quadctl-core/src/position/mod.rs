//! The position loop: output-feedback tracking of a flat-output trajectory
//! (position to snap, yaw to its second derivative) in 6-DOF, around any attitude law.
//!
//! * [`flat`]: the flat map, desired force and yaw → `(q_d, ω_d, ω̇_d)`.
//! * [`OfbPositionParams`]: the paper's altitude design (70), (79) extended to the three
//!   translational axes. It measures **position only** (and `q`, for the thrust's projection),
//!   like the paper's altitude loop: the filter `(e_f, p_f)` of (70) per axis replaces the
//!   velocity. The desired force is the model feed-forward `m̂(g e3 + p̈_d)` plus the robust
//!   feedback of (79) per axis.
//! * The attitude target needs `Ḟ` and `F̈`. The feedback of (79) holds `sgn(·)` and has no
//!   measured derivative (it would need the velocity), so it passes through a second-order
//!   **command filter** whose states are its value and derivative; the feed-forward's derivatives
//!   are the reference's jerk and snap. The thrust magnitude takes the unfiltered force, as (79)
//!   does.
//! * [`PositionLoop`]: the position loop with an attitude law as a parameter ([`AttitudeLaw`]:
//!   the paper's, PD, SO(3), RISE): the loop computes `u` and the target, the attitude law the
//!   torque.
//!
//! The derivation and the choices are in `docs/position-loop.md`.

pub mod flat;

use nalgebra::Vector3;

pub use flat::{
    AttitudeTarget, FlatGuards, FlatMap, FlatSample, ForceJet, attitude_from_force, thrust_axis,
};

use core::convert::Infallible;

use crate::controller::{Command, Controller, Eval, HeldTick, RunnerGuards};
use crate::error::{ControlError, ParamError, Term, positive};
use crate::ode::{OdeState, rk4_step};
use crate::ofb::{OfbInput, OutputMeasurement, TrackingReference};
use crate::quat::Quat;
use crate::scalar::{Lane, Real, c, finite, sgn, v3};
use crate::switching::Switching;

crate::defaults::params_type! {
    /// Gains of the output-feedback position loop ([`OfbPositionParams::force`]).
    pub struct OfbPositionParams<T> {
        /// `k1` per inertial axis (N): the robust gain of (79) on `sgn(e + e_f)`.
        pub k1_n: Vector3<T>,
        /// `k2` per axis: the filter gain of (70) (`r_f = p_f − (k2+1) e`).
        pub k2: Vector3<T>,
        /// `m̂` (kg) of the feed-forward `m̂(g e3 + p̈_d)`.
        pub mass_estimate_kg: T,
        /// `g` (m/s²) of the feed-forward.
        #[serde(default = "crate::defaults::nominal_g")]
        pub gravity_m_s2: T,
        /// Natural frequency `ω_c` of the command filter on the feedback force (rad/s).
        pub command_filter_rad_s: T,
        /// Damping `ζ_c` of the command filter.
        pub command_filter_damping: T,
        /// What replaces `sgn` in the robust term of x and y. Their force acts through the
        /// attitude loop and the command filter, whose lag turns a held sign into a limit cycle
        /// of amplitude ∝ `k1`: default a boundary layer.
        pub lateral_switch: Switching<T>,
        /// What replaces `sgn` in the robust term of z, whose force acts directly (the paper's
        /// altitude loop (79): sign, held per step).
        pub vertical_switch: Switching<T>,
        /// Smallest `‖F‖` accepted (N).
        pub guard_force_min_n: T,
        /// Largest desired tilt (deg) of the thrust direction from the vertical.
        pub guard_tilt_max_deg: T,
        /// `r` of the similarity rule (`docs/vehicles.md`): the feedback force is `r·F_fb`, so
        /// that the error dynamics per unit mass are those of the gains on the paper's 2 kg.
        /// Default 1.
        #[serde(default = "crate::defaults::one", skip_serializing_if = "crate::defaults::is_one")]
        pub force_scale: T,
    }
}

impl<T: Real> OfbPositionParams<T> {
    /// The paper's altitude gains (93) on z (`k1z = 9 N`, `k2z = 15`, held sign); on x and y
    /// `k1 = 2 N` in a boundary layer `sat(s/0.05 m)` and `k2 = 8`, slower than the paper's
    /// attitude loop (`docs/position-loop.md` shows why and the sweep that chose them);
    /// `m̂ = mass_kg`, a command filter at 20 rad/s critically damped, guards 0.1 m̂g and 60°;
    /// on another mass the feedback force scaled by `r = mass_kg / 2 kg` (the similarity rule).
    pub fn paper_like(mass_kg: T) -> Self {
        Self {
            k1_n: Vector3::new(c(2.0), c(2.0), c(9.0)),
            k2: Vector3::new(c(8.0), c(8.0), c(15.0)),
            mass_estimate_kg: mass_kg,
            gravity_m_s2: c(crate::defaults::NOMINAL_G_M_S2),
            command_filter_rad_s: c(20.0),
            command_filter_damping: T::one(),
            lateral_switch: Switching::Saturation { phi: c(0.05) },
            vertical_switch: Switching::Sign,
            guard_force_min_n: mass_kg * c(0.981),
            guard_tilt_max_deg: c(60.0),
            force_scale: mass_kg / c(2.0),
        }
    }

    /// Checks every gain (the error names the field).
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            if !(self.k1_n[i] >= T::zero() && self.k1_n[i].is_finite()) {
                return Err(ParamError {
                    field: ["k1_n[0]", "k1_n[1]", "k1_n[2]"][i],
                    value: crate::scalar::to_f64(self.k1_n[i]),
                    reason: "must be non-negative and finite",
                });
            }
            positive(["k2[0]", "k2[1]", "k2[2]"][i], self.k2[i])?;
        }
        positive("mass_estimate_kg", self.mass_estimate_kg)?;
        positive("force_scale", self.force_scale)?;
        positive("gravity_m_s2", self.gravity_m_s2)?;
        positive("command_filter_rad_s", self.command_filter_rad_s)?;
        positive("command_filter_damping", self.command_filter_damping)?;
        self.lateral_switch.validate("lateral_switch.phi")?;
        self.vertical_switch.validate("vertical_switch.phi")?;
        FlatGuards::new(self.guard_force_min_n, self.guard_tilt_max_deg).map(|_| ())
    }
}

/// State of the position loop: the filter (70) per axis and the command filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfbPositionState<T> {
    /// `e_f` of (70) per axis (m).
    pub e_f: Vector3<T>,
    /// `p_f` of (70) per axis (m).
    pub p_f: Vector3<T>,
    /// The command filter's output `F_c` (N): the filtered feedback force.
    pub f_c: Vector3<T>,
    /// Its derivative `Ḟ_c` (N/s).
    pub f_c_dot: Vector3<T>,
}

impl<T: Lane> OdeState<T> for OfbPositionState<T> {
    #[inline(always)]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            e_f: self.e_f + d.e_f * k,
            p_f: self.p_f + d.p_f * k,
            f_c: self.f_c + d.f_c * k,
            f_c_dot: self.f_c_dot + d.f_c_dot * k,
        }
    }
}

/// One evaluation of the position loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionEval<T> {
    /// The state derivative.
    pub derivative: OfbPositionState<T>,
    /// The force whose magnitude along the measured body z axis is the thrust: feed-forward plus
    /// unfiltered feedback (N).
    pub force_n: Vector3<T>,
    /// The force jet of the attitude target: feed-forward plus the command filter's output.
    pub jet: ForceJet<T>,
    /// `e = p_d − p` (m), the sign of (69).
    pub e_m: Vector3<T>,
}

impl<S: Lane> OfbPositionParams<S> {
    /// `sgn(e + e_f)` of (79) per axis, held over a step.
    #[inline]
    pub fn hold(&self, x: &OfbPositionState<S>, e: &Vector3<S>) -> Vector3<S> {
        v3(|i| sgn(e[i] + x.e_f[i]))
    }

    /// The evaluation at state `x`, position error `e = p_d − p` and the reference `r`:
    /// per axis the filter (70) and the law (79) (without `m̂g`, added as feed-forward),
    /// `F = m̂(g e3 + p̈_d) + F_fb`; the command filter
    /// `F̈_c = ω_c²(F_fb − F_c) − 2ζ_c ω_c Ḟ_c`, and the jet
    /// `(m̂(g e3 + p̈_d) + F_c, m̂ p⃛_d + Ḟ_c, m̂ p⁗_d + F̈_c)`.
    #[inline]
    pub fn force(
        &self,
        x: &OfbPositionState<S>,
        e: &Vector3<S>,
        r: &FlatSample<S>,
        hold: &Vector3<S>,
    ) -> PositionEval<S> {
        let one = S::one();
        let k2p1 = self.k2.add_scalar(one);
        let r_f = x.p_f - k2p1.component_mul(e);
        let d_e_f = r_f - x.e_f;
        let d_p_f = -r_f - k2p1.component_mul(&(e + r_f)) + e - x.e_f;
        let sw = v3(|i| {
            let s = if i == 2 {
                &self.vertical_switch
            } else {
                &self.lateral_switch
            };
            s.apply(e[i] + x.e_f[i], hold[i])
        });
        // Scaled by r (1 on the paper's vehicle: the same bits).
        let f_fb = (self.k1_n.component_mul(&sw) - k2p1.component_mul(&r_f) + e) * self.force_scale;
        let m = self.mass_estimate_kg;
        let mut ff = r.a_m_s2 * m;
        ff.z += m * self.gravity_m_s2;
        let (wc, zc) = (self.command_filter_rad_s, self.command_filter_damping);
        let f_c_ddot = (f_fb - x.f_c) * (wc * wc) - x.f_c_dot * (c::<S>(2.0) * zc * wc);
        PositionEval {
            derivative: OfbPositionState {
                e_f: d_e_f,
                p_f: d_p_f,
                f_c: x.f_c_dot,
                f_c_dot: f_c_ddot,
            },
            force_n: ff + f_fb,
            jet: ForceJet {
                f_n: ff + x.f_c,
                f_dot: r.j_m_s3 * m + x.f_c_dot,
                f_ddot: r.s_m_s4 * m + f_c_ddot,
            },
            e_m: *e,
        }
    }

    /// The state at t = 0 from the first position error: `r_f(0) = 0` as the paper's altitude
    /// filter ((70): `p_f(0) = (k2+1) e(0)`), the command filter at rest at zero (the target
    /// starts at the reference's feed-forward).
    #[inline]
    pub fn initial_state(&self, e: &Vector3<S>) -> OfbPositionState<S> {
        OfbPositionState {
            e_f: Vector3::zeros(),
            p_f: self.k2.add_scalar(S::one()).component_mul(e),
            f_c: Vector3::zeros(),
            f_c_dot: Vector3::zeros(),
        }
    }
}

/// An attitude law the position loop can drive: how to build its input from what it senses and
/// the target. Its altitude term, if it has one, is given `z_d = z` (and `ż_d = ż`), so it rests;
/// its thrust is replaced by the position loop's.
pub trait AttitudeLaw<T: Real>: Controller<T> {
    /// What the law measures of the vehicle (the paper's law: `q` and `z`; a full-state law `q`,
    /// `ω`, `z`, `ż`).
    type Sensed: crate::measurement::Sensed<T>;
    /// The measured attitude `q`.
    fn attitude(sensed: &Self::Sensed) -> Quat<T>;
    /// The law's input for the target.
    fn input(sensed: &Self::Sensed, target: &AttitudeTarget<T>) -> Self::Input;
}

impl<T: Real> AttitudeLaw<T> for crate::ofb::Xian2015Ofb<T> {
    type Sensed = OutputMeasurement<T>;
    fn attitude(s: &OutputMeasurement<T>) -> Quat<T> {
        s.q
    }
    fn input(s: &OutputMeasurement<T>, t: &AttitudeTarget<T>) -> OfbInput<T> {
        OfbInput {
            meas: *s,
            reference: TrackingReference {
                q_d: t.q_d,
                omega_d_rad_s: t.omega_d_rad_s,
                omega_d_dot_rad_s2: t.omega_d_dot_rad_s2,
                z_d_m: s.z_m,
            },
        }
    }
}

/// [`AttitudeLaw`] for full-state laws (`Input = FullStateInput<T>`), invoked by the module
/// that defines them.
macro_rules! full_state_attitude_law {
    ($($law:ty),*) => {$(
        impl<T: $crate::scalar::Real> $crate::position::AttitudeLaw<T> for $law {
            type Sensed = $crate::measurement::FullStateMeasurement<T>;
            fn attitude(s: &Self::Sensed) -> $crate::quat::Quat<T> {
                s.q
            }
            fn input(
                s: &Self::Sensed,
                t: &$crate::position::AttitudeTarget<T>,
            ) -> $crate::full_state::FullStateInput<T> {
                $crate::full_state::FullStateInput {
                    meas: *s,
                    reference: $crate::full_state::FullReference {
                        q_d: t.q_d,
                        omega_d_rad_s: t.omega_d_rad_s,
                        omega_d_dot_rad_s2: t.omega_d_dot_rad_s2,
                        z_d_m: s.z_m,
                        zdot_d_m_s: s.zdot_m_s,
                        zddot_d_m_s2: T::zero(),
                    },
                }
            }
        }
    )*};
}
pub(crate) use full_state_attitude_law;

/// The input of a [`PositionLoop`]: the measured position (no velocity), what the attitude law
/// senses, and the flat reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionInput<T, M> {
    /// Measured position `p` (m, inertial).
    pub p_m: Vector3<T>,
    /// What the attitude law measures (for the paper's law: `q` and `z` only).
    pub sensed: M,
    /// The flat reference at this instant.
    pub reference: FlatSample<T>,
}

impl<T: Real, M: crate::measurement::Sensed<T>> PositionInput<T, M> {
    /// The input from the canonical measurement: the position and what the attitude law senses
    /// (for the paper's law `q` and `z` only: no velocity).
    #[inline(always)]
    pub fn new(m: &crate::measurement::Measurement<T>, reference: FlatSample<T>) -> Self {
        PositionInput {
            p_m: m.p_m,
            sensed: M::sensed(m),
            reference,
        }
    }
}

/// State of a [`PositionLoop`]: the position loop's and the attitude law's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionLoopState<T, A> {
    /// The position loop's filters.
    pub position: OfbPositionState<T>,
    /// The attitude law's state.
    pub attitude: A,
}

impl<T: Real, A: OdeState<T>> OdeState<T> for PositionLoopState<T, A> {
    #[inline]
    fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            position: self.position.add_scaled(k, &d.position),
            attitude: self.attitude.add_scaled(k, &d.attitude),
        }
    }
}

/// Held terms of a [`PositionLoop`]: the position signs, and what the step's start computed
/// (`None` when the start failed a guard: the evaluation reports which).
#[derive(Clone, Copy, Debug)]
pub struct PositionLoopHold<T, H, P> {
    /// `sgn(e + e_f)` per axis.
    pub position: Vector3<T>,
    /// The step's start.
    pub start: Option<StepStart<T, H, P>>,
}

/// What a [`PositionLoop`] step's start computes: its position evaluation and attitude target,
/// and the attitude law's prepared input and held terms for that target.
#[derive(Clone, Copy, Debug)]
pub struct StepStart<T, H, P> {
    /// The position evaluation at the start.
    pub position: PositionEval<T>,
    /// The attitude target at the start.
    pub target: AttitudeTarget<T>,
    /// The attitude law's input-only terms for it.
    pub attitude_pre: P,
    /// The attitude law's held terms.
    pub attitude_hold: H,
}

/// Diagnostics of a [`PositionLoop`] evaluation.
#[derive(Clone, Copy, Debug)]
pub struct PositionLoopDiag<T, D> {
    /// The attitude target handed to the attitude law.
    pub target: AttitudeTarget<T>,
    /// The force of the thrust (N, inertial).
    pub force_n: Vector3<T>,
    /// `e = p_d − p` (m).
    pub e_m: Vector3<T>,
    /// The attitude law's diagnostics.
    pub attitude: D,
}

/// The output-feedback position loop around the attitude law `A` (see the module docs).
///
/// ```
/// use quadctl_core::nalgebra::{SMatrix, Vector3};
/// use quadctl_core::ofb::{OutputMeasurement, Xian2015Ofb, Xian2015Params};
/// use quadctl_core::position::{FlatSample, OfbPositionParams, PositionInput, PositionLoop};
/// use quadctl_core::{Quat, Sampled};
///
/// let vbar = SMatrix::from_fn(|i, k| ((i + 2 * k) % 5) as f64 / 5.0 - 0.4);
/// let attitude = Xian2015Ofb::new(Xian2015Params::paper(vbar))?;
/// let mut ctl = Sampled::new(PositionLoop::new(OfbPositionParams::paper_like(2.0), attitude)?);
/// let input = PositionInput {
///     p_m: Vector3::new(0.0, 0.0, 1.0),
///     sensed: OutputMeasurement { q: Quat::identity(), z_m: 1.0 }, // no velocity, no ω
///     reference: FlatSample::hover(Vector3::new(0.5, 0.0, 1.0), 0.0),
/// };
/// let tick = ctl.step(&input, 1e-3).expect("inside the guards");
/// // Half a metre short in x: the loop asks for thrust ≈ m g and the target leans towards +x.
/// assert!((tick.command.thrust_n - 2.0 * 9.81).abs() < 10.0);
/// assert!(tick.diag.force_n.x > 0.0);
/// # Ok::<(), quadctl_core::ParamError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionLoop<T, A> {
    position: OfbPositionParams<T>,
    guards: FlatGuards<T>,
    attitude: A,
}

impl<T: Real, A: AttitudeLaw<T>> PositionLoop<T, A> {
    /// The loop with validated position gains around the (validated) attitude law.
    pub fn new(position: OfbPositionParams<T>, attitude: A) -> Result<Self, ParamError> {
        position.validate()?;
        Ok(Self {
            guards: FlatGuards::new(position.guard_force_min_n, position.guard_tilt_max_deg)?,
            position,
            attitude,
        })
    }

    /// The position gains.
    pub fn position(&self) -> &OfbPositionParams<T> {
        &self.position
    }

    /// The attitude law.
    pub fn attitude(&self) -> &A {
        &self.attitude
    }

    fn checked_error(input: &PositionInput<T, A::Sensed>) -> Result<Vector3<T>, ControlError> {
        if !finite(input.p_m.sum()) {
            return Err(ControlError::NonFinite {
                term: Term::Measurement,
            });
        }
        if !finite(input.reference.finiteness_sum()) {
            return Err(ControlError::NonFinite {
                term: Term::Reference,
            });
        }
        Ok(input.reference.p_m - input.p_m)
    }

    /// The position evaluation, the target and the attitude law's input at state `x`.
    #[allow(clippy::type_complexity)]
    fn target(
        &self,
        x: &OfbPositionState<T>,
        input: &PositionInput<T, A::Sensed>,
        hold: &Vector3<T>,
    ) -> Result<(PositionEval<T>, AttitudeTarget<T>, A::Input), ControlError> {
        let e = Self::checked_error(input)?;
        let sum = x.e_f.sum() + x.p_f.sum() + x.f_c.sum() + x.f_c_dot.sum();
        if !finite(sum) {
            return Err(ControlError::NonFinite { term: Term::State });
        }
        let ev = self.position.force(x, &e, &input.reference, hold);
        let r = &input.reference;
        let q = A::attitude(&input.sensed);
        let map = attitude_from_force(&ev.jet, [r.yaw_rad, r.yaw_rate_rad_s, r.yaw_acc_rad_s2], &q);
        map.check(&self.guards)?;
        Ok((ev, map.target, A::input(&input.sensed, &map.target)))
    }
}

impl<T: Real, A: AttitudeLaw<T>> Controller<T> for PositionLoop<T, A> {
    type Input = PositionInput<T, A::Sensed>;
    type State = PositionLoopState<T, A::State>;
    type Hold = PositionLoopHold<T, A::Hold, A::Prepared>;
    type Diag = PositionLoopDiag<T, A::Diag>;
    // The attitude law's input depends on the loop's state: nothing is input-only.
    type Prepared = PositionInput<T, A::Sensed>;

    fn runner_guards(&self) -> RunnerGuards {
        // q_d is taken in the hemisphere of q, so e0 = q·q_d ≥ 0 at every evaluation; the
        // attitude law's own guards are kept.
        self.attitude.runner_guards()
    }

    fn initial_state(&self, input: &Self::Input) -> Result<Self::State, ControlError> {
        let e = Self::checked_error(input)?;
        let position = self.position.initial_state(&e);
        let hold = self.position.hold(&position, &e);
        let (_, _, a_in) = self.target(&position, input, &hold)?;
        Ok(PositionLoopState {
            position,
            attitude: self.attitude.initial_state(&a_in)?,
        })
    }

    fn hold(&self, x: &Self::State, input: &Self::Prepared) -> Self::Hold {
        let e = input.reference.p_m - input.p_m;
        let position = self.position.hold(&x.position, &e);
        let start = self
            .target(&x.position, input, &position)
            .and_then(|(ev, target, a_in)| {
                let pre = self.attitude.prepare(&a_in)?;
                Ok(StepStart {
                    position: ev,
                    target,
                    attitude_hold: self.attitude.hold(&x.attitude, &pre),
                    attitude_pre: pre,
                })
            })
            .ok();
        PositionLoopHold { position, start }
    }

    fn prepare(&self, input: &Self::Input) -> Result<Self::Prepared, ControlError> {
        Self::checked_error(input)?;
        Ok(*input)
    }

    fn eval_prepared(
        &self,
        x: &Self::State,
        input: &Self::Prepared,
        hold: &Self::Hold,
    ) -> Result<Eval<T, Self::State, Self::Diag>, ControlError> {
        let (ev, target, a_in) = self.target(&x.position, input, &hold.position)?;
        let pre = self.attitude.prepare(&a_in)?;
        let Some(a_hold) = hold.start.map(|s| s.attitude_hold) else {
            // The step's start failed a guard, yet this stage passed them. A runner evaluates the
            // start first, which reports that guard; reached otherwise, the hold is missing.
            return Err(ControlError::NonFinite { term: Term::State });
        };
        let a = self.attitude.eval_prepared(&x.attitude, &pre, &a_hold)?;
        let b3 = thrust_axis(&A::attitude(&input.sensed));
        Ok(Eval {
            command: Command {
                thrust_n: ev.force_n.dot(&b3),
                torque_nm: a.command.torque_nm,
            },
            derivative: PositionLoopState {
                position: ev.derivative,
                attitude: a.derivative,
            },
            diag: PositionLoopDiag {
                target,
                force_n: ev.force_n,
                e_m: ev.e_m,
                attitude: a.diag,
            },
        })
    }

    /// A sampled tick: the attitude target of the tick's start is held over the tick, as every
    /// law's input is in a sampled tick, so the attitude law runs its own tick (the paper's law:
    /// its NN weights in closed form) on it; the position loop's filters advance by RK4 with the
    /// measurement held. The flat map and the attitude law's input terms are computed once.
    fn held_tick(
        &self,
        x: &Self::State,
        input: &Self::Prepared,
        hold: &Self::Hold,
        h: T,
    ) -> Result<HeldTick<T, Self::Diag, Self::State>, ControlError> {
        let Some(start) = hold.start else {
            // Recompute to name the failed guard.
            let (_, _, a_in) = self.target(&x.position, input, &hold.position)?;
            self.attitude.prepare(&a_in)?;
            return Err(ControlError::NonFinite { term: Term::State });
        };
        let a =
            self.attitude
                .held_tick(&x.attitude, &start.attitude_pre, &start.attitude_hold, h)?;
        let e = input.reference.p_m - input.p_m;
        let Ok(position) = rk4_step(
            &x.position,
            h,
            Some(start.position.derivative),
            |_, xs: &OfbPositionState<T>| {
                Ok::<_, Infallible>(
                    self.position
                        .force(xs, &e, &input.reference, &hold.position)
                        .derivative,
                )
            },
        );
        let b3 = thrust_axis(&A::attitude(&input.sensed));
        Ok(HeldTick {
            command: Command {
                thrust_n: start.position.force_n.dot(&b3),
                torque_nm: a.command.torque_nm,
            },
            diag: PositionLoopDiag {
                target: start.target,
                force_n: start.position.force_n,
                e_m: start.position.e_m,
                attitude: a.diag,
            },
            next: PositionLoopState {
                position,
                attitude: a.next,
            },
        })
    }
}
