//! Unit quaternions in the paper's conventions (Section 3.1).
//!
//! * scalar first: `q = [q0, qv]`;
//! * Hamilton product, body-rate kinematics (4): `q̇ = ½ B(q) ω`;
//! * `R(q)` of (3) maps **inertial** coordinates to **body** coordinates (`Ṙ = −S(ω) R`);
//! * error (8): `e_q = q_d* ⊗ q` (actual relative to desired).

use core::ops::Mul;

use nalgebra::{Matrix3, Matrix4x3, Vector3};

use crate::scalar::{Lane, Real, c};

/// `S(ξ)` of (2): the skew-symmetric matrix with `S(a) b = a × b`.
#[inline]
pub fn skew<T: Lane>(v: &Vector3<T>) -> Matrix3<T> {
    let z = T::zero();
    Matrix3::new(z, -v.z, v.y, v.z, z, -v.x, -v.y, v.x, z)
}

/// `a × b`, as nalgebra's `cross` computes it (the same products and differences, so the same
/// bits), but always inlined: an outlined call from the lock-step engine's AVX2 loop runs
/// without AVX2, and nalgebra's generic `cross` was outlined there.
#[inline(always)]
pub fn cross<T: Lane>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// A quaternion `[q0, qv]`, scalar first. Unit norm is maintained by the user (the simulator
/// renormalises after every integration step, errata "How to integrate").
///
/// ```
/// use quadctl_core::Quat;
/// use quadctl_core::nalgebra::Vector3;
/// use quadctl_core::quat::attitude_error;
///
/// let q = Quat::from_axis_angle(&Vector3::z(), 0.5_f64); // yaw +0.5 rad
/// let q_d = Quat::from_axis_angle(&Vector3::x(), 0.2);
///
/// // The error quaternion (8) of identical attitudes is the identity.
/// let e = attitude_error(&q, &q);
/// assert!((e.w - 1.0).abs() < 1e-15 && e.v.norm() < 1e-15);
///
/// // (8) is `q_d* ⊗ q`, actual relative to desired.
/// let (e, e_mul) = (attitude_error(&q, &q_d), q_d.conj() * q);
/// assert!((e.w - e_mul.w).abs() < 1e-15 && (e.v - e_mul.v).norm() < 1e-15);
///
/// // `R(q)` of (3) maps inertial to body coordinates: after a yaw of +0.5 rad the inertial
/// // x axis is seen at −0.5 rad in the body frame.
/// let x_body = q.rotation_matrix() * Vector3::x();
/// assert!((x_body - Vector3::new(0.5_f64.cos(), -0.5_f64.sin(), 0.0)).norm() < 1e-15);
/// assert!((q.angle_rad() - 0.5).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat<T> {
    /// Scalar part `q0`.
    pub w: T,
    /// Vector part `qv = [q1, q2, q3]`.
    pub v: Vector3<T>,
}

impl<T: nalgebra::Scalar + Copy> Quat<T> {
    /// `f` of each component (e.g. one lane of a lane quaternion, or a change of precision).
    #[inline(always)]
    pub fn map<U: nalgebra::Scalar>(&self, f: impl Fn(T) -> U) -> Quat<U> {
        Quat {
            w: f(self.w),
            v: self.v.map(&f),
        }
    }
}

/// Roll φ, pitch θ, yaw ψ in rad (ZYX), as in (68).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Euler<T> {
    /// Roll φ about body x (rad), in (−π, π].
    pub roll_rad: T,
    /// Pitch θ about body y (rad), in [−π/2, π/2].
    pub pitch_rad: T,
    /// Yaw ψ about body z (rad), in (−π, π].
    pub yaw_rad: T,
}

impl<T: Lane> Quat<T> {
    /// `[q0, q1, q2, q3]`.
    #[inline]
    pub fn new(q0: T, q1: T, q2: T, q3: T) -> Self {
        Self {
            w: q0,
            v: Vector3::new(q1, q2, q3),
        }
    }

    /// The identity rotation `[1, 0, 0, 0]`.
    #[inline]
    pub fn identity() -> Self {
        Self {
            w: T::one(),
            v: Vector3::zeros(),
        }
    }

    #[inline]
    /// From `[q0, q1, q2, q3]`.
    pub fn from_array(a: [T; 4]) -> Self {
        Self::new(a[0], a[1], a[2], a[3])
    }

    #[inline]
    /// `[q0, q1, q2, q3]`.
    pub fn to_array(&self) -> [T; 4] {
        [self.w, self.v.x, self.v.y, self.v.z]
    }

    #[inline]
    /// The 4-vector dot product `q0 o0 + qv·ov`.
    pub fn dot(&self, o: &Self) -> T {
        self.w * o.w + self.v.dot(&o.v)
    }

    #[inline]
    /// `‖q‖² = q0² + qvᵀqv`.
    pub fn norm_squared(&self) -> T {
        self.dot(self)
    }

    #[inline]
    /// `‖q‖` (1 for a unit quaternion).
    pub fn norm(&self) -> T {
        self.norm_squared().simd_sqrt()
    }

    /// The conjugate `q* = [q0, −qv]` (the inverse of a unit quaternion).
    #[inline]
    pub fn conj(&self) -> Self {
        Self {
            w: self.w,
            v: -self.v,
        }
    }

    #[inline]
    /// `k q`, each component scaled by `k`.
    pub fn scale(&self, k: T) -> Self {
        Self {
            w: self.w * k,
            v: self.v * k,
        }
    }

    /// `self + k d`, the update used by explicit integrators.
    #[inline]
    pub fn add_scaled(&self, k: T, d: &Self) -> Self {
        Self {
            w: self.w + k * d.w,
            v: self.v + d.v * k,
        }
    }

    /// `R(q)` of (3): `(q0² − qvᵀqv) I + 2 qv qvᵀ − 2 q0 S(qv)`, inertial → body.
    #[inline]
    pub fn rotation_matrix(&self) -> Matrix3<T> {
        let two = c::<T>(2.0);
        Matrix3::identity() * (self.w * self.w - self.v.dot(&self.v))
            + self.v * self.v.transpose() * two
            - skew(&self.v) * (two * self.w)
    }

    /// `B(q)` of (5): `[−qvᵀ; q0 I + S(qv)]` (4×3).
    #[inline]
    pub fn b_matrix(&self) -> Matrix4x3<T> {
        let bv = b_v(self);
        let mut b = Matrix4x3::zeros();
        b.fixed_view_mut::<1, 3>(0, 0)
            .copy_from(&(-self.v).transpose());
        b.fixed_view_mut::<3, 3>(1, 0).copy_from(&bv);
        b
    }

    /// Kinematics (4)/(5): `q̇ = ½ B(q) ω` with `ω` the body rate (rad/s).
    #[inline(always)]
    pub fn kinematics(&self, omega: &Vector3<T>) -> Self {
        let h = c::<T>(0.5);
        Self {
            w: -self.v.dot(omega) * h,
            v: (omega * self.w + cross(&self.v, omega)) * h,
        }
    }

    /// The attitude whose body axes, in inertial coordinates, are `b1`, `b2`, `b3` (an
    /// orthonormal right-handed triad: the columns of `R(q)ᵀ`, body → inertial), so that
    /// `R(q)` of (3) is `[b1 b2 b3]ᵀ`. Shepperd's method, the branch of the largest of
    /// `tr R, R11, R22, R33` chosen per lane (well conditioned everywhere); the sign is the one
    /// with `q · near ≥ 0` (the hemisphere of `near`, e.g. the measured attitude).
    #[inline]
    pub fn from_body_axes(
        b1: &Vector3<T>,
        b2: &Vector3<T>,
        b3: &Vector3<T>,
        near: &Quat<T>,
    ) -> Self {
        let (one, quarter) = (T::one(), c::<T>(0.25));
        let (r00, r11, r22) = (b1.x, b2.y, b3.z);
        let tr = r00 + r11 + r22;
        // R_ij (body → inertial, row i, column j) = b_j[i].
        let (d21, d02, d10) = (b2.z - b3.y, b3.x - b1.z, b1.y - b2.x);
        let (s01, s02, s12) = (b1.y + b2.x, b3.x + b1.z, b3.y + b2.z);
        let half_root = |x: T| (x.simd_max(T::zero())).simd_sqrt() * c::<T>(0.5);
        let w = half_root(one + tr);
        let x = half_root(one + r00 - r11 - r22);
        let y = half_root(one - r00 + r11 - r22);
        let z = half_root(one - r00 - r11 + r22);
        let (iw, ix, iy, iz) = (quarter / w, quarter / x, quarter / y, quarter / z);
        let by_w = Self::new(w, d21 * iw, d02 * iw, d10 * iw);
        let by_x = Self::new(d21 * ix, x, s01 * ix, s02 * ix);
        let by_y = Self::new(d02 * iy, s01 * iy, y, s12 * iy);
        let by_z = Self::new(d10 * iz, s02 * iz, s12 * iz, z);
        let sel = |m: crate::scalar::Mask<T>, a: Self, b: Self| Self {
            w: a.w.select(m, b.w),
            v: Vector3::new(
                a.v.x.select(m, b.v.x),
                a.v.y.select(m, b.v.y),
                a.v.z.select(m, b.v.z),
            ),
        };
        let xy = sel(r00.simd_ge(r11), by_x, by_y);
        let xyz = sel(r00.simd_max(r11).simd_ge(r22), xy, by_z);
        let q = sel(tr.simd_ge(r00.simd_max(r11).simd_max(r22)), by_w, xyz);
        let flip = q.dot(near).simd_lt(T::zero());
        q.scale((-one).select(flip, one))
    }

    /// `cos θ cos φ = 1 − 2(q1² + q2²)` (the tilt factor of (1) and (67)).
    #[inline]
    pub fn tilt_factor(&self) -> T {
        T::one() - c::<T>(2.0) * (self.v.x * self.v.x + self.v.y * self.v.y)
    }
}

impl<T: Real> Quat<T> {
    /// The rotation by `angle_rad` about the unit vector `axis`: `[cos(φ/2), k sin(φ/2)]`.
    #[inline]
    pub fn from_axis_angle(axis: &Vector3<T>, angle_rad: T) -> Self {
        let half = angle_rad * c::<T>(0.5);
        Self {
            w: half.cos(),
            v: axis * half.sin(),
        }
    }

    /// `q/‖q‖`, or `None` when the norm is zero or not finite.
    #[inline]
    pub fn normalized(&self) -> Option<Self> {
        let n = self.norm();
        if n > T::zero() && n.is_finite() {
            Some(self.scale(T::one() / n))
        } else {
            None
        }
    }

    /// Euler angles of (68), with `atan2` (errata) and the pitch argument clamped to [−1, 1].
    pub fn euler(&self) -> Euler<T> {
        let two = c::<T>(2.0);
        let (q0, q1, q2, q3) = (self.w, self.v.x, self.v.y, self.v.z);
        let sp = (two * (q0 * q2 - q1 * q3)).clamp(-T::one(), T::one());
        Euler {
            roll_rad: (two * (q0 * q1 + q2 * q3)).atan2(T::one() - two * (q1 * q1 + q2 * q2)),
            pitch_rad: sp.asin(),
            yaw_rad: (two * (q0 * q3 + q1 * q2)).atan2(T::one() - two * (q2 * q2 + q3 * q3)),
        }
    }

    /// The rotation angle `2 acos(|q0|)` in [0, π] (rad) of a unit quaternion.
    #[inline]
    pub fn angle_rad(&self) -> T {
        let w = self.w.abs().min(T::one());
        c::<T>(2.0) * w.acos()
    }
}

/// Hamilton product `a ⊗ b = [a0 b0 − a·b, a0 b + b0 a + a × b]`.
impl<T: Lane> Mul for Quat<T> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Self {
            w: self.w * b.w - self.v.dot(&b.v),
            v: b.v * self.w + self.v * b.w + cross(&self.v, &b.v),
        }
    }
}

/// `B_v = q0 I + S(qv)`, the lower block of `B(q)` (5); for the error quaternion this is
/// `B_ev` of (15), with `det(B_ev) = e0` (24).
#[inline]
pub fn b_v<T: Lane>(q: &Quat<T>) -> Matrix3<T> {
    Matrix3::identity() * q.w + skew(&q.v)
}

/// The attitude error (8): `e0 = q0 q0d + qvᵀ qvd`, `ev = q0d qv − q0 qvd + S(qv) qvd`,
/// i.e. `e_q = q_d* ⊗ q`.
#[inline(always)]
pub fn attitude_error<T: Lane>(q: &Quat<T>, q_d: &Quat<T>) -> Quat<T> {
    Quat {
        w: q.w * q_d.w + q.v.dot(&q_d.v),
        v: q.v * q_d.w - q_d.v * q.w + cross(&q.v, &q_d.v),
    }
}

/// `R̃ = R Rdᵀ` of (10), from the error quaternion: `(e0² − evᵀev) I + 2 ev evᵀ − 2 e0 S(ev)`.
#[inline]
pub fn rotation_error<T: Lane>(e_q: &Quat<T>) -> Matrix3<T> {
    e_q.rotation_matrix()
}

/// `ω̃ = ω − R̃ ω_d` of (12) (body frame, rad/s).
#[inline]
pub fn angular_velocity_error<T: Lane>(
    omega: &Vector3<T>,
    e_q: &Quat<T>,
    omega_d: &Vector3<T>,
) -> Vector3<T> {
    omega - rotation_error(e_q) * omega_d
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::{F64x4, gather, lane};

    /// `cross` is nalgebra's `cross` bit for bit (signed zeros and non-finite values included),
    /// per lane as alone, and `S(a) b` of (2) up to rounding.
    /// The bits of `x`, every NaN as the one canonical NaN: IEEE leaves a NaN's sign to the
    /// implementation, and the debug and release builds order the operands differently.
    fn nan_bits(x: f64) -> u64 {
        if x.is_nan() {
            f64::NAN.to_bits()
        } else {
            x.to_bits()
        }
    }

    #[test]
    fn cross_is_nalgebras_bit_for_bit() {
        let vals = [
            0.3,
            -1.7,
            2.5e-9,
            -0.0,
            0.0,
            1e300,
            f64::INFINITY,
            f64::NAN,
            -4.25,
        ];
        let mut cases = 0;
        for (i, a0) in vals.iter().enumerate() {
            for b0 in &vals {
                let a = Vector3::new(*a0, vals[(i + 2) % vals.len()], -0.75);
                let b = Vector3::new(1.25, *b0, vals[(i + 5) % vals.len()]);
                let (mine, theirs) = (cross(&a, &b), a.cross(&b));
                // IEEE leaves a NaN's sign to the implementation (and the debug and release
                // builds order the operands differently): a NaN is compared as a NaN.
                let bits = |x: f64| {
                    if x.is_nan() {
                        f64::NAN.to_bits()
                    } else {
                        x.to_bits()
                    }
                };
                assert_eq!(mine.map(bits), theirs.map(bits), "{a:?} × {b:?}");
                cases += 1;
            }
        }
        assert_eq!(cases, vals.len() * vals.len());
        let (a, b) = (Vector3::new(0.3, -1.7, 2.2), Vector3::new(-0.4, 0.9, 1.1));
        assert!((cross(&a, &b) - skew(&a) * b).norm() < 1e-15);
        let al: Vector3<F64x4> = Vector3::new(
            gather(|l| vals[l]),
            gather(|l| vals[l + 4]),
            gather(|l| vals[8 - l]),
        );
        let bl: Vector3<F64x4> = Vector3::new(
            gather(|l| vals[8 - 2 * l]),
            gather(|l| vals[l + 1]),
            gather(|l| vals[l * 2]),
        );
        let cl = cross(&al, &bl);
        for l in 0..4 {
            let one = cross(&al.map(|x| lane(x, l)), &bl.map(|x| lane(x, l)));
            assert_eq!(cl.map(|x| nan_bits(lane(x, l))), one.map(nan_bits));
        }
    }
}
