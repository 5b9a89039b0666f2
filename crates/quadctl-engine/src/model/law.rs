//! The controllers a scenario can fly, behind one type the runner drives.
//!
//! Each law keeps its own typed input in `quadctl-core`: the paper's output-feedback law takes an
//! `OfbInput` (attitude and altitude only), the full-state baselines a `FullStateInput` (with ω
//! and ż). [`AnyLaw`] is the sensor boundary: from the [`SensorReading`] of a step it builds exactly the
//! input its law declares, so an output-feedback law can never read a velocity.

use nalgebra::Vector3;
use quadctl_core::baseline::rise::{RiseFullState, RiseHold, RisePrepared, RiseState};
use quadctl_core::baseline::{BaselineDiag, FullReference, FullStateInput};
use quadctl_core::controller::{Controller, Eval, HeldTick};
use quadctl_core::measurement::Measurement;
use quadctl_core::ode::{OdeState, Stateless};
use quadctl_core::ofb::{
    OfbDiag, OfbInput, OfbPrepared, OfbState, OutputMeasurement, SwitchHold, Xian2015Ofb,
};
use quadctl_core::position::{OfbPositionState, PositionLoop};
use quadctl_core::{ControlError, Quat};

use crate::plant::PlantState;

/// What a law may measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Measures {
    /// Attitude and altitude only (the paper's output feedback).
    OutputOnly,
    /// Attitude, body rate, altitude and vertical speed.
    FullState,
    /// Attitude, body rate, position and velocity (the full-pose baselines).
    FullPose,
}

/// Everything known about one instant: the (sensor) measurement of attitude and altitude, the
/// true rates (only full-state laws receive them), and the full reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorReading {
    /// The sensor's measurement of attitude and altitude (noise, bias, delay applied).
    pub meas: OutputMeasurement<f64>,
    /// The plant's true body rate `ω` (rad/s); read only by full-state laws.
    pub omega_rad_s: Vector3<f64>,
    /// The plant's true vertical speed `ż` (m/s, up); read only by full-state laws.
    pub zdot_m_s: f64,
    /// The reference at the instant (`q_d` of (7), `ω_d`, `ω̇_d`, `z_d` and its derivatives).
    pub reference: FullReference<f64>,
}

impl SensorReading {
    /// What is known at an instant: the measurement, the true rates of the plant, the reference.
    #[inline]
    pub fn new(
        meas: OutputMeasurement<f64>,
        plant: &PlantState,
        reference: FullReference<f64>,
    ) -> Self {
        Self {
            meas,
            omega_rad_s: plant.omega_rad_s,
            zdot_m_s: plant.zdot_m_s,
            reference,
        }
    }

    /// The canonical measurement (`PlantState::measured`), without the horizontal position and
    /// velocity, which an attitude law does not read (NaN).
    #[inline]
    pub fn measurement(&self) -> Measurement<f64> {
        Measurement::attitude_altitude(self.meas.q, self.omega_rad_s, self.meas.z_m, self.zdot_m_s)
    }

    /// The output-feedback input: no ω, no ż.
    #[inline]
    pub fn output(&self) -> OfbInput<f64> {
        OfbInput::new(&self.measurement(), self.reference.tracking())
    }

    /// The full-state input.
    #[inline]
    pub fn full(&self) -> FullStateInput<f64> {
        FullStateInput::new(&self.measurement(), self.reference)
    }
}

/// Diagnostics common to every law (zero where a law has no such signal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommonDiag {
    /// `e_q` of (8).
    pub e_q: Quat<f64>,
    /// `e_z = z_d − z` of (69) (m).
    pub e_z_m: f64,
    /// NN output `n̂` of (37) (zero for the baselines).
    pub n_hat: Vector3<f64>,
    /// `u_eq = u cosθcosφ` (N), the vertical force the law asks for: (79) for the paper's law.
    pub u_eq_n: f64,
    /// `cos θ cos φ` of (67) at the measured attitude.
    pub tilt: f64,
    /// Output-feedback filter signals `e_f`, `r_f` of (29) and `e_fz`, `r_fz` of (70).
    pub e_f: Vector3<f64>,
    /// `r_f = p − (k2+1) e_v` of (29).
    pub r_f: Vector3<f64>,
    /// `e_fz` of (70).
    pub e_fz: f64,
    /// `r_fz = p_z − (k2z+1) e_z` of (70).
    pub r_fz: f64,
    /// A full-pose law's attitude target, force and position error (`None` for an attitude
    /// law on the paper's references). A position loop's `e_f`, `e_fz`, `r_fz` are zero
    /// here: its filters are in the law's state.
    pub pose: Option<PoseDiag>,
}

impl CommonDiag {
    /// From the law's diagnostics and the filter states `e_f`, `e_fz` it was evaluated at.
    pub(crate) fn ofb(d: &OfbDiag<f64>, e_f: Vector3<f64>, e_fz: f64) -> Self {
        Self {
            e_q: d.e_q,
            e_z_m: d.e_z_m,
            n_hat: d.n_hat,
            u_eq_n: d.u_eq_n,
            tilt: d.tilt,
            e_f,
            r_f: d.r_f,
            e_fz,
            r_fz: d.r_fz,
            pose: None,
        }
    }
    pub(crate) fn baseline(d: &BaselineDiag<f64>) -> Self {
        Self {
            e_q: d.e_q,
            e_z_m: d.e_z_m,
            n_hat: Vector3::zeros(),
            u_eq_n: d.u_eq_n,
            tilt: d.tilt,
            e_f: Vector3::zeros(),
            r_f: Vector3::zeros(),
            e_fz: 0.0,
            r_fz: 0.0,
            pose: None,
        }
    }
}

/// [`AnyLaw`] and what it asks of each law, from the registry's entries.
macro_rules! any_law {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $cv:ident, [$($place:ident)?], $sum:literal)),*]
        [$(($fv:ident, $fkind:literal, $flaw:ident, $fparams:ident, $fcv:ident,
            [$($fplace:ident)?], $fsum:literal)),*]
    ) => {
        /// The laws quadctl flies: each law of the registry (`quadctl_core::registry`), and the
        /// position loop around each attitude law.
        // Copy and allocation-free by design: boxing the large variant would put the hot path on
        // the heap.
        #[allow(clippy::large_enum_variant)]
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum AnyLaw {
            $(
                #[doc = concat!("`kind = \"", $kind, "\"`: ", $sum, ".")]
                $v(quadctl_core::registry::$law<f64>),
            )*
            $(
                #[doc = concat!("The position loop around `kind = \"", $kind, "\"` (on a trajectory).")]
                $pv(PositionLoop<f64, quadctl_core::registry::$law<f64>>),
            )*
            $(
                #[doc = concat!("`kind = \"", $fkind, "\"`: ", $fsum, ".")]
                $fv(quadctl_core::registry::$flaw<f64>),
            )*
        }

        $(scalar_attitude!($class, $law);)*

        impl AnyLaw {
            /// What the law reads: the paper's law (alone or in the position loop) output only,
            /// the attitude baselines full state, the full-pose baselines full pose.
            pub fn measures(&self) -> Measures {
                match self {
                    $(AnyLaw::$v(_) | AnyLaw::$pv(_) => measures!($class),)*
                    $(AnyLaw::$fv(_) => Measures::FullPose,)*
                }
            }

            /// The law on a position trajectory: an attitude law inside the output-feedback
            /// position loop with params `p` (validated by [`PositionLoop::new`]); a full-pose
            /// law as it is.
            pub fn in_position_loop(
                self,
                p: quadctl_core::position::OfbPositionParams<f64>,
            ) -> Result<AnyLaw, quadctl_core::ParamError> {
                Ok(match self {
                    $(AnyLaw::$v(a) => AnyLaw::$pv(PositionLoop::new(p, a)?),)*
                    pose => pose,
                })
            }

            /// Whether the law tracks a position trajectory (the engine gives it the position
            /// and the flat reference).
            pub fn is_pose(&self) -> bool {
                !matches!(self, $(AnyLaw::$v(_))|*)
            }
        }

        impl Controller<f64> for AnyLaw {
            type Input = SensorReading;
            type State = AnyState;
            type Hold = AnyHold;
            type Diag = CommonDiag;
            type Prepared = AnyPrepared;

            fn runner_guards(&self) -> quadctl_core::RunnerGuards {
                match self {
                    $(AnyLaw::$v(c) => c.runner_guards(),)*
                    $(AnyLaw::$pv(c) => c.runner_guards(),)*
                    $(AnyLaw::$fv(c) => c.runner_guards(),)*
                }
            }

            fn initial_state(&self, t: &SensorReading) -> Result<AnyState, ControlError> {
                match self {
                    $(AnyLaw::$v(c) => c.initial_any(t),)*
                    // A full-pose law's input is the position and the flat reference, which a
                    // `SensorReading` does not carry: the engine flies it (`crate::batch`), never
                    // through this impl.
                    _ => Err(mismatch()),
                }
            }

            #[inline]
            fn hold(&self, x: &AnyState, pre: &AnyPrepared) -> AnyHold {
                match self {
                    $(AnyLaw::$v(c) => c.hold_any(x, pre),)*
                    _ => [0.0; 4],
                }
            }

            #[inline]
            fn prepare(&self, t: &SensorReading) -> Result<AnyPrepared, ControlError> {
                match self {
                    $(AnyLaw::$v(c) => c.prepare_any(t),)*
                    _ => Err(mismatch()),
                }
            }

            /// Each law's own sampled tick (the paper's law computes its NN weights' step in
            /// closed form: the scalar run must take it to compute a lock-step lane's bits).
            #[inline]
            fn held_tick(
                &self,
                x: &AnyState,
                pre: &AnyPrepared,
                hold: &AnyHold,
                h: f64,
            ) -> Result<HeldTick<f64, CommonDiag, AnyState>, ControlError> {
                match self {
                    $(AnyLaw::$v(c) => c.held_tick_any(self, x, pre, hold, h),)*
                    _ => quadctl_core::controller::held_tick_rk4(self, x, pre, hold, h),
                }
            }

            #[inline]
            fn eval_prepared(
                &self,
                x: &AnyState,
                pre: &AnyPrepared,
                hold: &AnyHold,
            ) -> Result<Eval<f64, AnyState, CommonDiag>, ControlError> {
                match self {
                    $(AnyLaw::$v(c) => c.eval_any(x, pre, hold),)*
                    _ => Err(mismatch()),
                }
            }
        }
    };
}

/// What an attitude law measures, by its class.
macro_rules! measures {
    (ofb) => {
        Measures::OutputOnly
    };
    ($class:ident) => {
        Measures::FullState
    };
}

/// A stateless law's [`ScalarAttitude`] (the other classes' are written below).
macro_rules! scalar_attitude {
    (stateless, $law:ident) => {
        impl ScalarAttitude for quadctl_core::registry::$law<f64> {
            fn initial_any(&self, t: &SensorReading) -> Result<AnyState, ControlError> {
                self.initial_state(&t.full()).map(|_| AnyState::Stateless)
            }
            fn prepare_any(&self, t: &SensorReading) -> Result<AnyPrepared, ControlError> {
                // The whole evaluation: the input guards, then the command's checks.
                let pre = self.prepare(&t.full())?;
                Ok(AnyPrepared::Done(self.eval_prepared(
                    &Stateless,
                    &pre,
                    &(),
                )?))
            }
            fn hold_any(&self, _: &AnyState, _: &AnyPrepared) -> AnyHold {
                [0.0; 4]
            }
            fn held_tick_any(
                &self,
                whole: &AnyLaw,
                x: &AnyState,
                pre: &AnyPrepared,
                hold: &AnyHold,
                h: f64,
            ) -> Result<HeldTick<f64, CommonDiag, AnyState>, ControlError> {
                quadctl_core::controller::held_tick_rk4(whole, x, pre, hold, h)
            }
            fn eval_any(
                &self,
                x: &AnyState,
                pre: &AnyPrepared,
                _: &AnyHold,
            ) -> Result<Eval<f64, AnyState, CommonDiag>, ControlError> {
                match (x, pre) {
                    (AnyState::Stateless, AnyPrepared::Done(e)) => Ok(Eval {
                        command: e.command,
                        derivative: AnyState::Stateless,
                        diag: CommonDiag::baseline(&e.diag),
                    }),
                    _ => Err(mismatch()),
                }
            }
        }
    };
    ($class:ident, $law:ident) => {};
}

/// What a scalar run of [`AnyLaw`] asks of an attitude law (its input from the
/// [`SensorReading`], its state, held terms and diagnostics as [`AnyLaw`]'s).
trait ScalarAttitude {
    fn initial_any(&self, t: &SensorReading) -> Result<AnyState, ControlError>;
    fn prepare_any(&self, t: &SensorReading) -> Result<AnyPrepared, ControlError>;
    fn hold_any(&self, x: &AnyState, pre: &AnyPrepared) -> AnyHold;
    /// `whole`: the law as an [`AnyLaw`] (a law without a closed-form tick takes the RK4 one).
    fn held_tick_any(
        &self,
        whole: &AnyLaw,
        x: &AnyState,
        pre: &AnyPrepared,
        hold: &AnyHold,
        h: f64,
    ) -> Result<HeldTick<f64, CommonDiag, AnyState>, ControlError>;
    fn eval_any(
        &self,
        x: &AnyState,
        pre: &AnyPrepared,
        hold: &AnyHold,
    ) -> Result<Eval<f64, AnyState, CommonDiag>, ControlError>;
}

quadctl_core::for_each_law!(any_law!);

/// The state of any law.
#[allow(clippy::large_enum_variant)] // as for AnyLaw
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyState {
    /// The paper's law: filters (29)/(70), `ξ2`, `Ŵ`.
    Ofb(OfbState<f64>),
    /// RISE's integrals `ν`, `ν_z` and `e2(0)`, `e2z(0)`.
    Rise(RiseState<f64>),
    /// PD and SO(3), which have no state.
    Stateless,
    /// The position loop's filters (70) and command filter (its attitude law's state is not
    /// shown).
    Position(OfbPositionState<f64>),
    /// The PX4-style cascade's velocity integral (m/s²).
    Px4(Vector3<f64>),
}

impl OdeState<f64> for AnyState {
    #[inline]
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        match (self, d) {
            (AnyState::Ofb(a), AnyState::Ofb(b)) => AnyState::Ofb(a.add_scaled(k, b)),
            (AnyState::Rise(a), AnyState::Rise(b)) => AnyState::Rise(a.add_scaled(k, b)),
            (AnyState::Position(a), AnyState::Position(b)) => {
                AnyState::Position(a.add_scaled(k, b))
            }
            (AnyState::Px4(a), AnyState::Px4(b)) => AnyState::Px4(a.add_scaled(k, b)),
            // A zero derivative (sampled mode) or a stateless law.
            (s, _) => *s,
        }
    }
}

/// Held sign terms of any law: attitude axes 1–3 and altitude (0 for smooth laws).
pub type AnyHold = [f64; 4];

/// Input-only terms of any law.
#[derive(Clone, Copy, Debug)]
pub enum AnyPrepared {
    /// The paper's law's input-only terms.
    Ofb(OfbPrepared<f64>),
    /// RISE's input-only terms.
    Rise(RisePrepared<f64>),
    /// A stateless law's whole evaluation (its command depends on the input alone).
    Done(Eval<f64, Stateless, BaselineDiag<f64>>),
}

fn ofb_hold(h: &AnyHold) -> SwitchHold<f64> {
    SwitchHold {
        attitude: Vector3::new(h[0], h[1], h[2]),
        altitude: h[3],
    }
}

fn rise_hold(h: &AnyHold) -> RiseHold<f64> {
    RiseHold {
        attitude: Vector3::new(h[0], h[1], h[2]),
        altitude: h[3],
    }
}

fn mismatch() -> ControlError {
    // A state of another law: a programming error of the runner, reported, never a panic.
    ControlError::NonFinite {
        term: quadctl_core::Term::State,
    }
}

/// The [`ScalarAttitude`] of a law with a state of its own: its variant of [`AnyState`] and
/// [`AnyPrepared`], its input from the reading (`output` or `full`), its held terms from and to
/// [`AnyHold`], and its diagnostics as [`CommonDiag`] (given the state they were evaluated at).
macro_rules! stateful_attitude {
    ($law:ty, $v:ident, $input:ident, $hold_in:expr, $hold_out:expr, $diag:expr) => {
        impl ScalarAttitude for $law {
            fn initial_any(&self, t: &SensorReading) -> Result<AnyState, ControlError> {
                Ok(AnyState::$v(self.initial_state(&t.$input())?))
            }
            fn prepare_any(&self, t: &SensorReading) -> Result<AnyPrepared, ControlError> {
                Ok(AnyPrepared::$v(self.prepare(&t.$input())?))
            }
            fn hold_any(&self, x: &AnyState, pre: &AnyPrepared) -> AnyHold {
                match (x, pre) {
                    (AnyState::$v(s), AnyPrepared::$v(p)) => ($hold_out)(self.hold(s, p)),
                    _ => [0.0; 4],
                }
            }
            fn held_tick_any(
                &self,
                _: &AnyLaw,
                x: &AnyState,
                pre: &AnyPrepared,
                hold: &AnyHold,
                h: f64,
            ) -> Result<HeldTick<f64, CommonDiag, AnyState>, ControlError> {
                let (AnyState::$v(s), AnyPrepared::$v(p)) = (x, pre) else {
                    return Err(mismatch());
                };
                let t = self.held_tick(s, p, &($hold_in)(hold), h)?;
                Ok(HeldTick {
                    command: t.command,
                    diag: ($diag)(&t.diag, s),
                    next: AnyState::$v(t.next),
                })
            }
            fn eval_any(
                &self,
                x: &AnyState,
                pre: &AnyPrepared,
                hold: &AnyHold,
            ) -> Result<Eval<f64, AnyState, CommonDiag>, ControlError> {
                let (AnyState::$v(s), AnyPrepared::$v(p)) = (x, pre) else {
                    return Err(mismatch());
                };
                let e = self.eval_prepared(s, p, &($hold_in)(hold))?;
                Ok(Eval {
                    command: e.command,
                    derivative: AnyState::$v(e.derivative),
                    diag: ($diag)(&e.diag, s),
                })
            }
        }
    };
}

stateful_attitude!(
    Xian2015Ofb<f64>,
    Ofb,
    output,
    ofb_hold,
    |h: SwitchHold<f64>| [h.attitude.x, h.attitude.y, h.attitude.z, h.altitude],
    |d: &OfbDiag<f64>, s: &OfbState<f64>| CommonDiag::ofb(d, s.e_f, s.e_fz)
);
stateful_attitude!(
    RiseFullState<f64>,
    Rise,
    full,
    rise_hold,
    |h: RiseHold<f64>| [h.attitude.x, h.attitude.y, h.attitude.z, h.altitude],
    |d: &BaselineDiag<f64>, _: &RiseState<f64>| CommonDiag::baseline(d)
);

/// What a full-pose law's views need of one lane: its attitude target and force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseDiag {
    /// `q_d` handed to the attitude law (the flat map's).
    pub q_d: Quat<f64>,
    /// `ω_d` (rad/s, desired frame).
    pub omega_d_rad_s: Vector3<f64>,
    /// The desired force (N, inertial).
    pub force_n: Vector3<f64>,
    /// `p_d − p` (m).
    pub e_m: Vector3<f64>,
}

impl PoseDiag {
    pub(crate) fn new<T: quadctl_core::Real>(
        t: &quadctl_core::position::AttitudeTarget<T>,
        force_n: &Vector3<T>,
        e_m: &Vector3<T>,
    ) -> Self {
        Self {
            q_d: t.q_d.map(quadctl_core::scalar::to_f64),
            omega_d_rad_s: t.omega_d_rad_s.map(quadctl_core::scalar::to_f64),
            force_n: force_n.map(quadctl_core::scalar::to_f64),
            e_m: e_m.map(quadctl_core::scalar::to_f64),
        }
    }
}
