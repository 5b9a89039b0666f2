//! The controllers a scenario can fly, behind one type the runner drives.
//!
//! Each law keeps its own typed input in `quadctl-core`: the paper's output-feedback law takes an
//! `OfbInput` (attitude and altitude only), the full-state baselines a `FullStateInput` (with ω
//! and ż). [`AnyLaw`] is the sensor boundary: from the [`SensorReading`] of a step it builds exactly the
//! input its law declares, so an output-feedback law can never read a velocity.

use nalgebra::Vector3;
use quadctl_core::baseline::geometric::GeometricSo3;
use quadctl_core::baseline::pd::PdFullState;
use quadctl_core::baseline::px4::Px4Cascade;
use quadctl_core::baseline::rise::{RiseFullState, RiseHold, RisePrepared, RiseState};
use quadctl_core::baseline::se3::LeeSe3;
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

/// The laws quadctl flies.
// Copy and allocation-free by design: boxing the large variant would put the hot path on the heap.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnyLaw {
    /// The paper's output-feedback law (`kind = "xian2015-ofb"`).
    Xian2015Ofb(Xian2015Ofb<f64>),
    /// Quaternion PD with gyroscopic compensation, full state (`kind = "pd-fullstate"`).
    PdFullState(PdFullState<f64>),
    /// Lee et al.'s SO(3) law, full state (`kind = "geometric-so3"`).
    GeometricSo3(GeometricSo3<f64>),
    /// Continuous RISE, full state (`kind = "rise-fullstate"`).
    RiseFullState(RiseFullState<f64>),
    /// The output-feedback position loop around the paper's law (`kind = "xian2015-ofb"` on a
    /// trajectory): position, `q` and `z` measured, no velocity, no ω.
    PositionOfb(PositionLoop<f64, Xian2015Ofb<f64>>),
    /// The position loop around quaternion PD (`kind = "pd-fullstate"` on a trajectory).
    PositionPd(PositionLoop<f64, PdFullState<f64>>),
    /// The position loop around the SO(3) law (`kind = "geometric-so3"` on a trajectory).
    PositionGeometric(PositionLoop<f64, GeometricSo3<f64>>),
    /// The position loop around RISE (`kind = "rise-fullstate"` on a trajectory).
    PositionRise(PositionLoop<f64, RiseFullState<f64>>),
    /// Lee et al.'s SE(3) law, full pose (`kind = "lee-se3"`).
    LeeSe3(LeeSe3<f64>),
    /// The PX4-style cascade, full pose (`kind = "px4-cascade"`).
    Px4Cascade(Px4Cascade<f64>),
}

impl AnyLaw {
    /// What the law reads: the paper's law (alone or in the position loop) output only, the
    /// attitude baselines full state, the full-pose baselines full pose.
    pub fn measures(&self) -> Measures {
        match self {
            AnyLaw::Xian2015Ofb(_) | AnyLaw::PositionOfb(_) => Measures::OutputOnly,
            AnyLaw::LeeSe3(_) | AnyLaw::Px4Cascade(_) => Measures::FullPose,
            _ => Measures::FullState,
        }
    }

    /// The law on a position trajectory: an attitude law inside the output-feedback position
    /// loop with params `p` (validated by [`PositionLoop::new`]); a full-pose law as it is.
    pub fn in_position_loop(
        self,
        p: quadctl_core::position::OfbPositionParams<f64>,
    ) -> Result<AnyLaw, quadctl_core::ParamError> {
        Ok(match self {
            AnyLaw::Xian2015Ofb(a) => AnyLaw::PositionOfb(PositionLoop::new(p, a)?),
            AnyLaw::PdFullState(a) => AnyLaw::PositionPd(PositionLoop::new(p, a)?),
            AnyLaw::GeometricSo3(a) => AnyLaw::PositionGeometric(PositionLoop::new(p, a)?),
            AnyLaw::RiseFullState(a) => AnyLaw::PositionRise(PositionLoop::new(p, a)?),
            pose => pose,
        })
    }

    /// Whether the law tracks a position trajectory (the engine gives it the position and the
    /// flat reference).
    pub fn is_pose(&self) -> bool {
        !matches!(
            self,
            AnyLaw::Xian2015Ofb(_)
                | AnyLaw::PdFullState(_)
                | AnyLaw::GeometricSo3(_)
                | AnyLaw::RiseFullState(_)
        )
    }
}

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

impl Controller<f64> for AnyLaw {
    type Input = SensorReading;
    type State = AnyState;
    type Hold = AnyHold;
    type Diag = CommonDiag;
    type Prepared = AnyPrepared;

    fn runner_guards(&self) -> quadctl_core::RunnerGuards {
        match self {
            AnyLaw::Xian2015Ofb(c) => c.runner_guards(),
            AnyLaw::RiseFullState(c) => c.runner_guards(),
            AnyLaw::PdFullState(c) => c.runner_guards(),
            AnyLaw::GeometricSo3(c) => c.runner_guards(),
            AnyLaw::PositionOfb(c) => c.runner_guards(),
            AnyLaw::PositionPd(c) => c.runner_guards(),
            AnyLaw::PositionGeometric(c) => c.runner_guards(),
            AnyLaw::PositionRise(c) => c.runner_guards(),
            AnyLaw::LeeSe3(c) => c.runner_guards(),
            AnyLaw::Px4Cascade(c) => c.runner_guards(),
        }
    }

    fn initial_state(&self, t: &SensorReading) -> Result<AnyState, ControlError> {
        Ok(match self {
            AnyLaw::Xian2015Ofb(c) => AnyState::Ofb(c.initial_state(&t.output())?),
            AnyLaw::RiseFullState(c) => AnyState::Rise(c.initial_state(&t.full())?),
            AnyLaw::PdFullState(c) => c.initial_state(&t.full()).map(|_| AnyState::Stateless)?,
            AnyLaw::GeometricSo3(c) => c.initial_state(&t.full()).map(|_| AnyState::Stateless)?,
            // A full-pose law's input is the position and the flat reference, which a `SensorReading`
            // does not carry: the engine flies it (`crate::batch`), never through this impl.
            _ => return Err(mismatch()),
        })
    }

    #[inline]
    fn hold(&self, x: &AnyState, pre: &AnyPrepared) -> AnyHold {
        match (self, x, pre) {
            (AnyLaw::Xian2015Ofb(c), AnyState::Ofb(s), AnyPrepared::Ofb(p)) => {
                let h = c.hold(s, p);
                [h.attitude.x, h.attitude.y, h.attitude.z, h.altitude]
            }
            (AnyLaw::RiseFullState(c), AnyState::Rise(s), AnyPrepared::Rise(p)) => {
                let RiseHold {
                    attitude: a,
                    altitude,
                } = c.hold(s, p);
                [a.x, a.y, a.z, altitude]
            }
            _ => [0.0; 4],
        }
    }

    #[inline]
    fn prepare(&self, t: &SensorReading) -> Result<AnyPrepared, ControlError> {
        Ok(match self {
            AnyLaw::Xian2015Ofb(c) => AnyPrepared::Ofb(c.prepare(&t.output())?),
            AnyLaw::RiseFullState(c) => AnyPrepared::Rise(c.prepare(&t.full())?),
            AnyLaw::PdFullState(c) => AnyPrepared::Done(c.prepare(&t.full())?),
            AnyLaw::GeometricSo3(c) => AnyPrepared::Done(c.prepare(&t.full())?),
            _ => return Err(mismatch()),
        })
    }

    /// Each law's own sampled tick (the paper's law computes its NN weights' step in closed
    /// form: the scalar run must take it to compute a lock-step lane's bits).
    #[inline]
    fn held_tick(
        &self,
        x: &AnyState,
        pre: &AnyPrepared,
        hold: &AnyHold,
        h: f64,
    ) -> Result<HeldTick<f64, CommonDiag, AnyState>, ControlError> {
        match (self, x, pre) {
            (AnyLaw::Xian2015Ofb(c), AnyState::Ofb(s), AnyPrepared::Ofb(p)) => {
                let t = c.held_tick(s, p, &ofb_hold(hold), h)?;
                Ok(HeldTick {
                    command: t.command,
                    diag: CommonDiag::ofb(&t.diag, s.e_f, s.e_fz),
                    next: AnyState::Ofb(t.next),
                })
            }
            (AnyLaw::RiseFullState(c), AnyState::Rise(s), AnyPrepared::Rise(p)) => {
                let t = c.held_tick(s, p, &rise_hold(hold), h)?;
                Ok(HeldTick {
                    command: t.command,
                    diag: CommonDiag::baseline(&t.diag),
                    next: AnyState::Rise(t.next),
                })
            }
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
        match (self, x, pre) {
            (AnyLaw::Xian2015Ofb(c), AnyState::Ofb(s), AnyPrepared::Ofb(p)) => {
                let e = c.eval_prepared(s, p, &ofb_hold(hold))?;
                Ok(Eval {
                    command: e.command,
                    derivative: AnyState::Ofb(e.derivative),
                    diag: CommonDiag::ofb(&e.diag, s.e_f, s.e_fz),
                })
            }
            (AnyLaw::RiseFullState(c), AnyState::Rise(s), AnyPrepared::Rise(p)) => {
                let e = c.eval_prepared(s, p, &rise_hold(hold))?;
                Ok(Eval {
                    command: e.command,
                    derivative: AnyState::Rise(e.derivative),
                    diag: CommonDiag::baseline(&e.diag),
                })
            }
            (
                AnyLaw::PdFullState(_) | AnyLaw::GeometricSo3(_),
                AnyState::Stateless,
                AnyPrepared::Done(e),
            ) => Ok(Eval {
                command: e.command,
                derivative: AnyState::Stateless,
                diag: CommonDiag::baseline(&e.diag),
            }),
            _ => Err(mismatch()),
        }
    }
}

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
