//! The signals of a full-state law: the reference it tracks ([`FullReference`]: attitude and
//! altitude with their derivatives), its input ([`FullStateInput`]: the measurement with ω and
//! `ż`, built from the canonical measurement) and the input's finiteness guards
//! ([`InputChecks`]), shared by the baselines and the position loop.

use nalgebra::Vector3;

use crate::error::{ControlError, Term};
use crate::measurement::{FullStateMeasurement, Measurement, Sensed};
use crate::quat::Quat;
use crate::scalar::{Lane, Mask, Real, finite, gather, lane};

crate::fields::lane_struct! {
    signal;
    /// The reference a full-state law tracks: attitude and its rates, altitude and its derivatives.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct FullReference<T> {
        /// Desired attitude `q_d` of (7) (unit, scalar first).
        pub q_d: Quat<T>,
        /// Desired body rate `ω_d` of (7), in the desired frame (rad/s).
        pub omega_d_rad_s: Vector3<T>,
        /// Its derivative `ω̇_d` (rad/s²).
        pub omega_d_dot_rad_s2: Vector3<T>,
        /// Desired altitude `z_d` of (90) (m, up).
        pub z_d_m: T,
        /// Its derivative `ż_d` (m/s).
        pub zdot_d_m_s: T,
        /// Its second derivative `z̈_d` (m/s²), the feed-forward of [`AltitudePd`](crate::baseline::AltitudePd).
        pub zddot_d_m_s2: T,
    }
}

impl<T: Copy> FullReference<T> {
    /// The part an output-feedback law tracks (`q_d`, its rates and `z_d`).
    #[inline]
    pub fn tracking(&self) -> crate::ofb::TrackingReference<T> {
        crate::ofb::TrackingReference {
            q_d: self.q_d,
            omega_d_rad_s: self.omega_d_rad_s,
            omega_d_dot_rad_s2: self.omega_d_dot_rad_s2,
            z_d_m: self.z_d_m,
        }
    }
}

/// Input of a full-state law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullStateInput<T> {
    /// What the law measures (velocities included).
    pub meas: FullStateMeasurement<T>,
    /// What the law tracks.
    pub reference: FullReference<T>,
}

impl<T: nalgebra::Scalar + Copy> FullStateInput<T> {
    /// The input from the canonical measurement: `q`, ω, the altitude and the vertical speed.
    #[inline(always)]
    pub fn new(m: &Measurement<T>, reference: FullReference<T>) -> Self {
        FullStateInput {
            meas: FullStateMeasurement::sensed(m),
            reference,
        }
    }
}

impl<T: nalgebra::Scalar + Copy> FullStateInput<T> {
    /// `f` of every component (one lane, or a change of precision).
    #[inline(always)]
    pub fn map<U: nalgebra::Scalar>(&self, f: impl Fn(T) -> U) -> FullStateInput<U> {
        FullStateInput {
            meas: self.meas.map(&f),
            reference: self.reference.map(&f),
        }
    }
}

impl<S: Lane> FullStateInput<S> {
    /// Lane `l` as a scalar input.
    #[inline]
    pub fn lane(&self, l: usize) -> FullStateInput<S::Element> {
        self.map(|x| lane(x, l))
    }

    /// One lane value per component from `S::LANES` runs' inputs (`p[l]` is lane `l`; a shorter
    /// slice repeats its last entry).
    pub fn gather(p: &[FullStateInput<S::Element>]) -> Self {
        let at = |l: usize| &p[l.min(p.len() - 1)];
        let g = |f: &dyn Fn(&FullStateInput<S::Element>) -> S::Element| gather::<S>(|l| f(at(l)));
        let q = |f: fn(&FullStateInput<S::Element>) -> Quat<S::Element>| Quat {
            w: g(&|i| f(i).w),
            v: Vector3::from_fn(|k, _| g(&|i| f(i).v[k])),
        };
        FullStateInput {
            meas: FullStateMeasurement {
                q: q(|i| i.meas.q),
                omega_rad_s: Vector3::from_fn(|k, _| g(&|i| i.meas.omega_rad_s[k])),
                z_m: g(&|i| i.meas.z_m),
                zdot_m_s: g(&|i| i.meas.zdot_m_s),
            },
            reference: FullReference {
                q_d: q(|i| i.reference.q_d),
                omega_d_rad_s: Vector3::from_fn(|k, _| g(&|i| i.reference.omega_d_rad_s[k])),
                omega_d_dot_rad_s2: Vector3::from_fn(|k, _| {
                    g(&|i| i.reference.omega_d_dot_rad_s2[k])
                }),
                z_d_m: g(&|i| i.reference.z_d_m),
                zdot_d_m_s: g(&|i| i.reference.zdot_d_m_s),
                zddot_d_m_s2: g(&|i| i.reference.zddot_d_m_s2),
            },
        }
    }

    /// The input guards' terms, per lane: see [`InputChecks`].
    #[inline(always)]
    pub fn checks(&self) -> InputChecks<S> {
        let (m, r) = (&self.meas, &self.reference);
        let v = |v: &Vector3<S>| poison(v.x) + poison(v.y) + poison(v.z);
        let q = |q: &Quat<S>| poison(q.w) + v(&q.v);
        InputChecks {
            meas: q(&m.q) + v(&m.omega_rad_s) + poison(m.z_m) + poison(m.zdot_m_s),
            reference: q(&r.q_d)
                + v(&r.omega_d_rad_s)
                + v(&r.omega_d_dot_rad_s2)
                + poison(r.z_d_m)
                + poison(r.zdot_d_m_s)
                + poison(r.zddot_d_m_s2),
        }
    }
}

impl<T: Real> FullStateInput<T> {
    /// The input guards of a full-state law, in order: measurement finite, reference finite.
    pub fn check(&self) -> Result<(), ControlError> {
        match self.checks().lane_error(0) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// `x − x`: `0` for a finite `x`, NaN for ±∞ and NaN. A sum of them is `0` exactly when every
/// term is finite (no overflow is possible, unlike a sum of the values themselves).
#[inline(always)]
#[allow(clippy::eq_op)] // `x − x` is the test, not a mistake
fn poison<S: Lane>(x: S) -> S {
    x - x
}

/// The finiteness guards of a [`FullStateInput`], per lane: each field is `0` when every
/// component of the measurement (resp. the reference) is finite, NaN otherwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputChecks<T> {
    /// `0` when every component of the measurement is finite, NaN otherwise.
    pub meas: T,
    /// `0` when every component of the reference is finite, NaN otherwise.
    pub reference: T,
}

impl<S: Lane> InputChecks<S> {
    /// Per lane: measurement and reference finite.
    #[inline(always)]
    pub fn ok(&self) -> Mask<S> {
        finite(self.meas) & finite(self.reference)
    }

    /// The first failed check of lane `l`: measurement, then reference.
    #[inline]
    pub fn lane_error(&self, l: usize) -> Option<ControlError> {
        use nalgebra::ComplexField;
        let term = if !lane(self.meas, l).is_finite() {
            Term::Measurement
        } else if !lane(self.reference, l).is_finite() {
            Term::Reference
        } else {
            return None;
        };
        Some(ControlError::NonFinite { term })
    }
}
