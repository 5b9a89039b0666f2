//! Errors of configuration and of a run. A run error says when, in which term, and why.

use quadctl_core::{AttitudeSingularity, ControlError};

/// A scenario that cannot be read or is not valid. `field` is the dotted path of the key.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// The text is not TOML, or does not have the scenario's shape (an unknown key, a wrong
    /// type); the message is the parser's, with the key path where it has one.
    #[error("cannot parse scenario: {0}")]
    Parse(String),
    /// A file other than a scenario (`what`: a vehicle, a campaign) that is not TOML or does
    /// not have its shape; the message is the parser's, with the key path where it has one.
    #[error("cannot parse {what}: {message}")]
    ParseOf {
        /// What the file is (`vehicle`, `campaign`).
        what: &'static str,
        /// The parser's message.
        message: String,
    },
    /// A study that cannot go on for a reason of its own (its optimiser's error, a stop before
    /// its first result); the message says which.
    #[error("{0}")]
    Study(String),
    /// A value outside its domain (a negative gain, an empty window, ...).
    #[error("invalid scenario: `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted key path of the value (`sim.step_s`, `controller.k2`).
        field: String,
        /// The value as written (`Debug`).
        value: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// An initial attitude no run can start from (`initial.q`); campaigns count it as the
    /// outcome of the run ([`InitialGuard::name`]).
    #[error("invalid scenario: `initial.q` = {value}: {reason}")]
    InitialState {
        /// Which guard rejects it.
        guard: InitialGuard,
        /// The attitude as written (`Debug`).
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A `--set KEY=VALUE` that cannot be parsed or applied (no `=`, a bad key path, a value
    /// that is not TOML, a key the scenario does not have).
    #[error("bad --set `{}`: {reason}", crate::text::quoted_at(assignment, 300))]
    Override {
        /// The assignment as given (`KEY=VALUE`, or the key path alone).
        assignment: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A command-line option other than `--set` (`--shard`, `--param`, `--params`,
    /// `--objective`, `--controllers`) that cannot be parsed or applied, named by its flag.
    #[error("bad {flag} `{value}`: {reason}")]
    Flag {
        /// The option (`--shard`).
        flag: &'static str,
        /// Its value as given (or the item of a list that is wrong).
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A preset name that is not embedded (its name as given).
    #[error("unknown preset `{0}` (see `quadctl presets`)")]
    UnknownPreset(String),
}

impl ConfigError {
    /// This error, if it is a scenario's [`ConfigError::Parse`], as the parse error of `what`
    /// (a file that uses the scenario's TOML reader but is not a scenario).
    pub fn parsing(self, what: &'static str) -> Self {
        match self {
            ConfigError::Parse(message) => ConfigError::ParseOf { what, message },
            e => e,
        }
    }

    /// [`ConfigError::Invalid`] of the key `field`, with `value` written by `Debug`.
    pub fn invalid(
        field: impl Into<String>,
        value: impl core::fmt::Debug,
        reason: impl Into<String>,
    ) -> Self {
        ConfigError::Invalid {
            field: field.into(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }
}

impl ConfigError {
    /// An initial attitude rejected by `guard`.
    pub fn initial(
        guard: InitialGuard,
        value: impl core::fmt::Debug,
        reason: impl Into<String>,
    ) -> Self {
        ConfigError::InitialState {
            guard,
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }
}

/// Why `initial.q` is rejected before t = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialGuard {
    /// Zero norm: not an attitude.
    NotAnAttitude,
    /// The attitude error is (near) 180°, where the law's `|e0|` barrier is singular.
    AttitudeBarrier,
    /// The tilt factor is below the law's guard of (67).
    TiltSingular,
}

impl InitialGuard {
    /// The outcome name, as the run guards of [`SimError::guard_name`].
    pub fn name(&self) -> &'static str {
        match self {
            InitialGuard::NotAnAttitude => "invalid_initial_state",
            InitialGuard::AttitudeBarrier => "attitude_barrier",
            InitialGuard::TiltSingular => "tilt_singular",
        }
    }
}

/// Which quaternion a guard refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// The plant attitude `q`.
    Q,
    /// The desired attitude `q_d` of (7).
    Qd,
}

impl core::fmt::Display for Which {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Which::Q => "q",
            Which::Qd => "q_d",
        })
    }
}

/// A state quantity watched by the divergence guard.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// `|z|` (m).
    Altitude,
    /// `|x|` or `|y|` (m), six-DOF plant.
    Horizontal,
    /// `|ż|` (m/s).
    VerticalSpeed,
    /// `|ẋ|` or `|ẏ|` (m/s), six-DOF plant.
    HorizontalSpeed,
    /// `|ω_i|`, one body rate (rad/s).
    BodyRate,
}

impl Quantity {
    /// The unit of the quantity and of its bound (`m`, `m/s`, `rad/s`).
    pub fn unit(&self) -> &'static str {
        match self {
            Quantity::Altitude | Quantity::Horizontal => "m",
            Quantity::VerticalSpeed | Quantity::HorizontalSpeed => "m/s",
            Quantity::BodyRate => "rad/s",
        }
    }
}

impl core::fmt::Display for Quantity {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Quantity::Altitude => "|z|",
            Quantity::Horizontal => "|x|,|y|",
            Quantity::VerticalSpeed => "|ż|",
            Quantity::HorizontalSpeed => "|ẋ|,|ẏ|",
            Quantity::BodyRate => "|ω_i|",
        })
    }
}

/// What stopped a run early.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum SimErrorKind {
    /// The control law failed a guard of its own (barrier, tilt, non-finite term).
    #[error("controller: {0}")]
    Control(#[from] ControlError),
    /// `|‖q‖ − 1|` or `|‖q_d‖ − 1|` after one step (before renormalising) exceeded
    /// `sim.norm_drift_tol`: the step is too long for the rotation.
    #[error("norm of {which} drifted by {drift:.3e} in one step (tolerance {tol:.1e})")]
    NormDrift {
        /// The quaternion that drifted.
        which: Which,
        /// `|‖·‖ − 1|` after the step.
        drift: f64,
        /// The tolerance `sim.norm_drift_tol`.
        tol: f64,
    },
    /// Only for laws that declare it ([`quadctl_core::RunnerGuards`]), citing their singular term.
    #[error(
        "e0 changed sign in one step ({before:.4} → {after:.4}): the attitude error crossed 180°, where the {at} is singular, without the |e0| guard seeing it (a quaternion sign discontinuity or a step too long for the rotation)"
    )]
    E0SignFlip {
        /// `e0` of (8) at the start of the step.
        before: f64,
        /// `e0` at its end (of the other sign).
        after: f64,
        /// The law's term that is singular at `e0 = 0`.
        at: AttitudeSingularity,
    },
    /// A NaN or infinity in the plant state after a step.
    #[error("non-finite plant state")]
    NonFiniteState,
    /// A finite state beyond the bounds of [`crate::runner::divergence`], which no physical run
    /// approaches.
    #[error(
        "state diverged: {quantity} = {value:.3e} {} beyond the divergence bound {bound:.0e} {}",
        quantity.unit(),
        quantity.unit()
    )]
    Diverged {
        /// The quantity out of bounds.
        quantity: Quantity,
        /// Its value (in [`Quantity::unit`]).
        value: f64,
        /// The bound it exceeded (in [`Quantity::unit`]).
        bound: f64,
    },
}

/// A run error with the time at which it happened.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("at t = {} s: {kind}", time_text(*.t_s))]
pub struct SimError {
    /// Simulation time at which the failure was found (s): that of the failing evaluation for a
    /// control error, the end of the step for a guard on the state after it.
    pub t_s: f64,
    /// What happened.
    pub kind: SimErrorKind,
}

/// A time of a run error: four decimals, or its own digits when those would round it to
/// another time (a stop at 5e-5 s read "0.0001").
fn time_text(t: f64) -> String {
    if t == 0.0 || t.abs() >= 1e-3 {
        format!("{t:.4}")
    } else {
        crate::text::approx(t)
    }
}

/// The machine-readable name of a control law's guard (the `guard` of a summary; also what
/// the Python laws per tick raise as `GuardError.guard`).
pub fn control_guard_name(e: &ControlError) -> &'static str {
    match e {
        ControlError::AttitudeBarrier { .. } => "attitude_barrier",
        ControlError::TiltSingular { .. } => "tilt_singular",
        ControlError::NonFinite { .. } => "non_finite_control",
        ControlError::ThrustDirection { .. } => "thrust_direction",
        ControlError::TiltLimit { .. } => "tilt_limit",
        ControlError::BodyTilt { .. } => "body_tilt",
    }
}

impl SimError {
    /// A short machine-readable name of the guard, for summaries.
    pub fn guard_name(&self) -> &'static str {
        match self.kind {
            SimErrorKind::Control(e) => control_guard_name(&e),
            SimErrorKind::NormDrift { .. } => "norm_drift",
            SimErrorKind::E0SignFlip { .. } => "e0_sign_flip",
            SimErrorKind::NonFiniteState => "non_finite_state",
            SimErrorKind::Diverged { .. } => "diverged",
        }
    }
}
