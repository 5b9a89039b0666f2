//! Rotor allocation (94) with erratum R11.
//!
//! ```text
//! u  =    f1 + f2 + f3 + f4
//! τ1 = l(−f1 − f2 + f3 + f4)
//! τ2 = l(−f1 + f2 + f3 − f4)
//! τ3 = c(−f1 + f2 − f3 + f4)     (R11: the printed row repeats τ2's signs, rank 3)
//! ```
//! The sign matrix `H` has orthogonal rows (`H Hᵀ = 4 I`), so `f = ¼ Hᵀ [u, τ1/l, τ2/l, τ3/c]`.

use crate::controller::Command;
use crate::error::ParamError;
use crate::scalar::{Real, c, to_f64};
use nalgebra::Vector3;

/// The sign rows of (94)/R11: every rotor at lever `l` about both body axes (an × frame).
const H_X: [[f64; 4]; 4] = [
    [1.0, 1.0, 1.0, 1.0],
    [-1.0, -1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0, 1.0],
];

/// A + frame: rotor 1 on +x, 2 on +y, 3 on −x, 4 on −y (`τ = Σ rᵢ × fᵢ e3`), opposite rotors
/// spinning the same way.
const H_PLUS: [[f64; 4]; 4] = [
    [1.0, 1.0, 1.0, 1.0],
    [0.0, 1.0, 0.0, -1.0],
    [-1.0, 0.0, 1.0, 0.0],
    [-1.0, 1.0, -1.0, 1.0],
];

/// Where the rotors sit. Config: `x`, `plus`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum RotorLayout {
    /// The rows of (94)/R11: rotors on the diagonals, each at lever `l` from both body axes
    /// (an × frame of arm length `l√2`). Rotor 1 at (+,−), 2 at (−,−), 3 at (−,+), 4 at (+,+).
    #[default]
    X,
    /// Rotors on the body axes at arm length `l`: 1 on +x, 2 on +y, 3 on −x, 4 on −y.
    Plus,
}

impl RotorLayout {
    fn rows(self) -> &'static [[f64; 4]; 4] {
        match self {
            RotorLayout::X => &H_X,
            RotorLayout::Plus => &H_PLUS,
        }
    }
}

/// The four-rotor mixer of (94)/R11 (× frame) or of a + frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadMixer<T> {
    /// `l` of (94): the moment arm of a rotor's thrust about the roll and pitch axes (m). Paper:
    /// 0.2 m. (× frame: arm length/√2; + frame: the arm length.)
    pub arm_m: T,
    /// `c` of (94): rotor drag-torque to thrust ratio (N·m per N). Paper: 0.25.
    pub yaw_coeff_m: T,
    /// Where the rotors sit (the sign pattern of the rows).
    pub layout: RotorLayout,
}

impl<T: Real> QuadMixer<T> {
    /// The mixer of (94)/R11 with arm `l` (m) and yaw coefficient `c` (m); both positive and finite.
    pub fn new(arm_m: T, yaw_coeff_m: T) -> Result<Self, ParamError> {
        Self::with_layout(RotorLayout::X, arm_m, yaw_coeff_m)
    }

    /// The mixer of `layout` with moment arm `l` (m) and yaw coefficient `c` (m).
    pub fn with_layout(layout: RotorLayout, arm_m: T, yaw_coeff_m: T) -> Result<Self, ParamError> {
        for (field, v) in [("arm_m", arm_m), ("yaw_coeff_m", yaw_coeff_m)] {
            if !(v > T::zero() && v.is_finite()) {
                return Err(ParamError {
                    field,
                    value: to_f64(v),
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self {
            arm_m,
            yaw_coeff_m,
            layout,
        })
    }

    /// Rotor thrusts `f = Hᵀ diag(1/‖hᵣ‖²) [u, τ1/l, τ2/l, τ3/c]` (N): the rows `hᵣ` of `H` are
    /// orthogonal, with `‖hᵣ‖² = 4` (× frame; (94): `f = ¼Hᵀ[…]`) or 4, 2, 2, 4 (+ frame).
    /// Unconstrained: may be negative.
    #[inline]
    pub fn allocate(&self, cmd: &Command<T>) -> [T; 4] {
        let w = [
            cmd.thrust_n,
            cmd.torque_nm.x / self.arm_m,
            cmd.torque_nm.y / self.arm_m,
            cmd.torque_nm.z / self.yaw_coeff_m,
        ];
        let h = self.layout.rows();
        match self.layout {
            RotorLayout::X => {
                let q = c::<T>(0.25);
                core::array::from_fn(|i| {
                    (0..4).fold(T::zero(), |acc, r| acc + c::<T>(h[r][i]) * w[r]) * q
                })
            }
            RotorLayout::Plus => {
                let inv = [0.25, 0.5, 0.5, 0.25];
                core::array::from_fn(|i| {
                    (0..4).fold(T::zero(), |acc, r| acc + c::<T>(h[r][i] * inv[r]) * w[r])
                })
            }
        }
    }

    /// The wrench (94) produced by rotor thrusts `f` (N).
    #[inline]
    pub fn wrench(&self, f: &[T; 4]) -> Command<T> {
        let h = self.layout.rows();
        let row = |r: usize| (0..4).fold(T::zero(), |acc, i| acc + c::<T>(h[r][i]) * f[i]);
        Command {
            thrust_n: row(0),
            torque_nm: Vector3::new(
                self.arm_m * row(1),
                self.arm_m * row(2),
                self.yaw_coeff_m * row(3),
            ),
        }
    }
}

/// Per-rotor thrust limits (N).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorLimits<T> {
    /// Smallest thrust a rotor produces (N), ≥ 0 (rotors do not push).
    pub f_min_n: T,
    /// Largest thrust a rotor produces (N).
    pub f_max_n: T,
}

impl<T: Real> RotorLimits<T> {
    /// Limits `0 ≤ f_min_n < f_max_n` (N), both finite.
    pub fn new(f_min_n: T, f_max_n: T) -> Result<Self, ParamError> {
        if !(f_min_n >= T::zero() && f_min_n.is_finite()) {
            return Err(ParamError {
                field: "f_min_n",
                value: to_f64(f_min_n),
                reason: "f_min must be finite and ≥ 0 (rotors do not push)",
            });
        }
        if !(f_max_n > f_min_n && f_max_n.is_finite()) {
            return Err(ParamError {
                field: "f_max_n",
                value: to_f64(f_max_n),
                reason: "f_max must be finite and greater than f_min",
            });
        }
        Ok(Self { f_min_n, f_max_n })
    }

    #[inline]
    fn contains(&self, f: T) -> bool {
        f >= self.f_min_n && f <= self.f_max_n
    }
}

/// How a wrench that the rotors cannot produce is reduced to one they can. Config: `clip`,
/// `preserve-thrust-roll-pitch`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SaturationPolicy {
    /// Allocate with (94), then clip each rotor to its limits. Simple; distorts all axes at once.
    Clip,
    /// Keep the collective thrust (clipped to 4·[f_min, f_max]) first, then as much of the
    /// roll/pitch torque as fits (one common scale factor, so its direction is kept), then as much
    /// of the yaw torque as fits. Yaw is the least valuable axis on a quadrotor: its authority
    /// comes from drag torque and its error does not tilt the thrust.
    PreserveThrustRollPitch,
}

/// The result of a limited allocation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Allocation<T> {
    /// Rotor thrusts within the limits (N).
    pub rotor_n: [T; 4],
    /// Whether the command had to be changed to fit.
    pub saturated: bool,
}

impl<T: Real> QuadMixer<T> {
    /// Rotor thrusts for `cmd` within `limits`. When the unconstrained allocation fits, it is
    /// returned unchanged (and reproduces `cmd` exactly through [`QuadMixer::wrench`]).
    pub fn allocate_limited(
        &self,
        cmd: &Command<T>,
        limits: &RotorLimits<T>,
        policy: SaturationPolicy,
    ) -> Allocation<T> {
        let f = self.allocate(cmd);
        if f.iter().all(|v| limits.contains(*v)) {
            return Allocation {
                rotor_n: f,
                saturated: false,
            };
        }
        let clip = |v: T| v.clamp(limits.f_min_n, limits.f_max_n);
        let rotor_n = match policy {
            SaturationPolicy::Clip => f.map(clip),
            SaturationPolicy::PreserveThrustRollPitch => {
                let four = c::<T>(4.0);
                let u = cmd
                    .thrust_n
                    .clamp(four * limits.f_min_n, four * limits.f_max_n);
                let base = u / four;
                let rp = self.allocate(&Command {
                    thrust_n: T::zero(),
                    torque_nm: Vector3::new(cmd.torque_nm.x, cmd.torque_nm.y, T::zero()),
                });
                let yaw = self.allocate(&Command {
                    thrust_n: T::zero(),
                    torque_nm: Vector3::new(T::zero(), T::zero(), cmd.torque_nm.z),
                });
                let a = largest_fit(&[base; 4], &rp, limits);
                let with_rp: [T; 4] = core::array::from_fn(|i| base + a * rp[i]);
                let b = largest_fit(&with_rp, &yaw, limits);
                // The final clip only removes rounding: the scale factors keep every rotor inside.
                core::array::from_fn(|i| clip(with_rp[i] + b * yaw[i]))
            }
        };
        Allocation {
            rotor_n,
            saturated: true,
        }
    }
}

/// The largest `s ∈ [0, 1]` with `base + s·d` inside the limits for every rotor (`base` inside).
fn largest_fit<T: Real>(base: &[T; 4], d: &[T; 4], limits: &RotorLimits<T>) -> T {
    let mut s = T::one();
    for i in 0..4 {
        let room = if d[i] > T::zero() {
            (limits.f_max_n - base[i]) / d[i]
        } else if d[i] < T::zero() {
            (limits.f_min_n - base[i]) / d[i]
        } else {
            continue;
        };
        s = s.min(room.max(T::zero()));
    }
    s
}
