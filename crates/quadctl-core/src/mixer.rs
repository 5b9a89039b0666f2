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

const H: [[f64; 4]; 4] = [
    [1.0, 1.0, 1.0, 1.0],
    [-1.0, -1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0, 1.0],
];

/// The "+"-free four-rotor mixer of (94)/R11.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadMixer<T> {
    /// `l` of (94): distance from the centre of mass to each rotor axis (m). Paper: 0.2 m.
    pub arm_m: T,
    /// `c` of (94): rotor drag-torque to thrust ratio (N·m per N). Paper: 0.25.
    pub yaw_coeff_m: T,
}

impl<T: Real> QuadMixer<T> {
    pub fn new(arm_m: T, yaw_coeff_m: T) -> Result<Self, ParamError> {
        for (field, v) in [("arm_m", arm_m), ("yaw_coeff_m", yaw_coeff_m)] {
            if !(v > T::zero() && v.is_finite()) {
                return Err(ParamError {
                    field,
                    value: to_f64(v),
                    reason: "must be positive and finite",
                });
            }
        }
        Ok(Self { arm_m, yaw_coeff_m })
    }

    /// Rotor thrusts `f = ¼ Hᵀ [u, τ1/l, τ2/l, τ3/c]` (N). Unconstrained: may be negative.
    #[inline]
    pub fn allocate(&self, cmd: &Command<T>) -> [T; 4] {
        let w = [
            cmd.thrust_n,
            cmd.torque_nm.x / self.arm_m,
            cmd.torque_nm.y / self.arm_m,
            cmd.torque_nm.z / self.yaw_coeff_m,
        ];
        let q = c::<T>(0.25);
        core::array::from_fn(|i| (0..4).fold(T::zero(), |acc, r| acc + c::<T>(H[r][i]) * w[r]) * q)
    }

    /// The wrench (94) produced by rotor thrusts `f` (N).
    #[inline]
    pub fn wrench(&self, f: &[T; 4]) -> Command<T> {
        let row = |r: usize| (0..4).fold(T::zero(), |acc, i| acc + c::<T>(H[r][i]) * f[i]);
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
