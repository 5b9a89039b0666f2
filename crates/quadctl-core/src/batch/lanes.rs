//! `L` independent `f64` values operated on together (structure of arrays). Every operation is
//! lane-wise and in the order the scalar code performs it, so that lane `l` of a batch computes
//! bit for bit what the scalar path computes for run `l` (IEEE-754 `+ − × ÷ √` are correctly
//! rounded, and Rust never contracts `a·b + c` into an FMA). The loops have a constant trip
//! count and no dependencies across lanes, so LLVM turns each one into one or two SIMD
//! instructions (SSE2 `f64x2`, or AVX `f64x4` where the caller enables it).

// Lane loops index several arrays in lock step; an index is clearer than zipped iterators.
#![allow(clippy::needless_range_loop)]

use core::ops::{Add, Div, Mul, Neg, Sub};

/// `L` lanes of `f64`.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(transparent)]
pub struct Lanes<const L: usize>(pub [f64; L]);

/// `L` lanes of a flag (a lane mask).
pub type Mask<const L: usize> = [bool; L];

impl<const L: usize> Lanes<L> {
    #[inline(always)]
    pub fn splat(x: f64) -> Self {
        Self([x; L])
    }

    #[inline(always)]
    pub fn zero() -> Self {
        Self([0.0; L])
    }

    #[inline(always)]
    pub fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let mut o = [0.0; L];
        for (l, v) in o.iter_mut().enumerate() {
            *v = f(l);
        }
        Self(o)
    }

    /// A scalar function applied to each lane (transcendental functions, `sgn`, `sat`).
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        let mut o = self.0;
        for v in &mut o {
            *v = f(*v);
        }
        Self(o)
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// Lane-wise `x.is_finite()`.
    #[inline(always)]
    pub fn finite(self) -> Mask<L> {
        let mut m = [false; L];
        for l in 0..L {
            m[l] = self.0[l].is_finite();
        }
        m
    }

    /// Lane `l` of `self` where `m[l]`, else of `other`.
    #[inline(always)]
    pub fn select(self, m: &Mask<L>, other: Self) -> Self {
        let mut o = other.0;
        for l in 0..L {
            if m[l] {
                o[l] = self.0[l];
            }
        }
        Self(o)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        #[allow(clippy::assign_op_pattern)]
        impl<const L: usize> $tr for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = self.0;
                for l in 0..L {
                    r[l] = r[l] $op o.0[l];
                }
                Self(r)
            }
        }
        /// With a value shared by all lanes on the right.
        #[allow(clippy::assign_op_pattern)]
        impl<const L: usize> $tr<f64> for Lanes<L> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                let mut r = self.0;
                for v in &mut r {
                    *v = *v $op o;
                }
                Self(r)
            }
        }
        /// With a value shared by all lanes on the left.
        #[allow(clippy::assign_op_pattern)]
        impl<const L: usize> $tr<Lanes<L>> for f64 {
            type Output = Lanes<L>;
            #[inline(always)]
            fn $f(self, o: Lanes<L>) -> Lanes<L> {
                let mut r = o.0;
                for v in &mut r {
                    *v = self $op *v;
                }
                Lanes(r)
            }
        }
    };
}
lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

impl<const L: usize> Neg for Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|v| -v)
    }
}

/// A 3-vector of lanes (`nalgebra::Vector3<f64>` per lane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<const L: usize> {
    pub x: Lanes<L>,
    pub y: Lanes<L>,
    pub z: Lanes<L>,
}

impl<const L: usize> V3<L> {
    #[inline(always)]
    pub fn zero() -> Self {
        Self::splat([0.0; 3])
    }

    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: [f64; 3]) -> Self {
        Self {
            x: Lanes::splat(v[0]),
            y: Lanes::splat(v[1]),
            z: Lanes::splat(v[2]),
        }
    }

    /// Gathers lane `l` from `f(l)`.
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> [f64; 3]) -> Self {
        Self {
            x: Lanes::from_fn(|l| f(l)[0]),
            y: Lanes::from_fn(|l| f(l)[1]),
            z: Lanes::from_fn(|l| f(l)[2]),
        }
    }

    #[inline(always)]
    pub fn lane(&self, l: usize) -> [f64; 3] {
        [self.x.0[l], self.y.0[l], self.z.0[l]]
    }

    #[inline(always)]
    pub fn get(&self, i: usize) -> Lanes<L> {
        [self.x, self.y, self.z][i]
    }

    #[inline(always)]
    pub fn map(self, f: impl Fn(Lanes<L>) -> Lanes<L>) -> Self {
        Self {
            x: f(self.x),
            y: f(self.y),
            z: f(self.z),
        }
    }

    #[inline(always)]
    pub fn zip(self, o: Self, f: impl Fn(Lanes<L>, Lanes<L>) -> Lanes<L>) -> Self {
        Self {
            x: f(self.x, o.x),
            y: f(self.y, o.y),
            z: f(self.z, o.z),
        }
    }

    /// Each component times a per-lane scalar.
    #[inline(always)]
    pub fn scale(self, k: Lanes<L>) -> Self {
        self.map(|v| v * k)
    }

    /// Each component times a shared scalar.
    #[inline(always)]
    pub fn scale_by(self, k: f64) -> Self {
        self.map(|v| v * k)
    }

    #[inline(always)]
    pub fn component_mul(self, o: Self) -> Self {
        self.zip(o, |a, b| a * b)
    }

    #[inline(always)]
    pub fn component_div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }

    /// `nalgebra`'s 3-vector dot product: `a0·b0 + a1·b1 + a2·b2`, left to right.
    #[inline(always)]
    pub fn dot(&self, o: &Self) -> Lanes<L> {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// `nalgebra`'s cross product, component by component.
    #[inline(always)]
    pub fn cross(&self, b: &Self) -> Self {
        Self {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }

    /// `self + d·k` (the scalar path's `add_scaled` of a vector).
    #[inline(always)]
    pub fn add_scaled(&self, k: f64, d: &Self) -> Self {
        *self + d.scale_by(k)
    }

    /// `x + y + z`: finite exactly when the scalar path's finiteness sum (`nalgebra`'s `sum`,
    /// which starts from 0) is finite.
    #[inline(always)]
    pub fn sum(&self) -> Lanes<L> {
        self.x + self.y + self.z
    }
}

impl<const L: usize> Add for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.zip(o, |a, b| a + b)
    }
}

impl<const L: usize> Sub for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.zip(o, |a, b| a - b)
    }
}

impl<const L: usize> Neg for V3<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

/// A unit quaternion per lane, scalar first (the paper's convention, as [`crate::Quat`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuatL<const L: usize> {
    pub w: Lanes<L>,
    pub v: V3<L>,
}

impl<const L: usize> QuatL<L> {
    #[inline(always)]
    pub fn from_fn(f: impl Fn(usize) -> crate::Quat<f64>) -> Self {
        Self {
            w: Lanes::from_fn(|l| f(l).w),
            v: V3::from_fn(|l| {
                let q = f(l);
                [q.v.x, q.v.y, q.v.z]
            }),
        }
    }

    #[inline(always)]
    pub fn lane(&self, l: usize) -> crate::Quat<f64> {
        let v = self.v.lane(l);
        crate::Quat::new(self.w.0[l], v[0], v[1], v[2])
    }

    /// `cos θ cos φ = 1 − 2(q1² + q2²)` of (67), as [`crate::Quat::tilt_factor`].
    #[inline(always)]
    pub fn tilt_factor(&self) -> Lanes<L> {
        1.0 - 2.0 * (self.v.x * self.v.x + self.v.y * self.v.y)
    }

    /// `q̇ = ½ B(q) ω` of (4), as [`crate::Quat::kinematics`].
    #[inline(always)]
    pub fn kinematics(&self, omega: &V3<L>) -> Self {
        Self {
            w: -self.v.dot(omega) * 0.5,
            v: (omega.scale(self.w) + self.v.cross(omega)).scale_by(0.5),
        }
    }

    #[inline(always)]
    pub fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Self {
            w: self.w + k * d.w,
            v: self.v.add_scaled(k, &d.v),
        }
    }

    /// `‖q‖ = √(q0² + qv·qv)`, as [`crate::Quat::norm`].
    #[inline(always)]
    pub fn norm(&self) -> Lanes<L> {
        (self.w * self.w + self.v.dot(&self.v)).map(nalgebra::ComplexField::sqrt)
    }

    #[inline(always)]
    pub fn scale(&self, k: Lanes<L>) -> Self {
        Self {
            w: self.w * k,
            v: self.v.scale(k),
        }
    }
}

/// `e_q = q_d* ⊗ q` of (8) for a shared `q_d`, as [`crate::quat::attitude_error`].
#[inline(always)]
pub fn attitude_error<const L: usize>(q: &QuatL<L>, q_d: &crate::Quat<f64>) -> QuatL<L> {
    let qd = V3::splat([q_d.v.x, q_d.v.y, q_d.v.z]);
    QuatL {
        w: q.w * q_d.w + q.v.dot(&qd),
        v: q.v.scale_by(q_d.w) - qd.scale(q.w) + q.v.cross(&qd),
    }
}
