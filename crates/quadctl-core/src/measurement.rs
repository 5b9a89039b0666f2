//! The sensor boundary. One canonical measurement, [`Measurement`] (attitude, body rate,
//! position, velocity: what a sensor suite reports at an instant), and the three things a law
//! may measure of it, each with its one constructor ([`Sensed::sensed`]): the paper's output
//! feedback only `q` and the altitude ([`OutputMeasurement`]: it has no velocity field, so an
//! output-feedback law cannot read one), a full-state law also ω and `ż`
//! ([`FullStateMeasurement`]), a full-pose law all of it ([`FullPoseMeasurement`]). Every law
//! input (`OfbInput::new`, `FullStateInput::new`, `Se3Input::new`, `PositionInput::new`) is
//! built through it, by the engine, the Python laws and the C API alike.

use nalgebra::{Scalar, Vector3};

use crate::quat::Quat;
use crate::scalar::{Lane, c};

/// What the paper measures (Section 3.4, 4.1): attitude and altitude. There is deliberately no
/// angular-rate or vertical-speed field: an output-feedback law cannot read velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutputMeasurement<T> {
    /// Measured attitude `q` (unit, scalar first).
    pub q: Quat<T>,
    /// Measured altitude `z` (m, up).
    pub z_m: T,
}

crate::fields::lane_struct! {
    signal;
    /// A full-state measurement: attitude, body rate, altitude and vertical speed.
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct FullStateMeasurement<T> {
        /// Measured attitude `q` (unit, scalar first).
        pub q: Quat<T>,
        /// Body angular velocity ω (rad/s).
        pub omega_rad_s: Vector3<T>,
        /// Measured altitude `z` (m, up).
        pub z_m: T,
        /// Measured vertical speed `ż` (m/s, up).
        pub zdot_m_s: T,
    }
}

/// A full-pose measurement: attitude, body rate, position and velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FullPoseMeasurement<T> {
    /// Attitude `q` (unit, scalar first, inertial → body as (3)).
    pub q: Quat<T>,
    /// Body rate ω (rad/s).
    pub omega_rad_s: Vector3<T>,
    /// Position `p` (m, inertial, z up).
    pub p_m: Vector3<T>,
    /// Velocity `v` (m/s, inertial).
    pub v_m_s: Vector3<T>,
}

/// The canonical measurement: everything a law may be given at an instant (the full pose).
pub type Measurement<T> = FullPoseMeasurement<T>;

impl<T: Lane> FullPoseMeasurement<T> {
    /// What an attitude law can be given: `q`, ω, the altitude `z` and the vertical speed `ż`;
    /// the horizontal position and velocity, which no attitude law reads, are NaN (so a reader
    /// of them would be seen at once). An output-feedback caller passes NaN for ω and `ż` too:
    /// its input type has no field for them.
    #[inline(always)]
    pub fn attitude_altitude(q: Quat<T>, omega_rad_s: Vector3<T>, z_m: T, zdot_m_s: T) -> Self {
        let nan: T = c(f64::NAN);
        FullPoseMeasurement {
            q,
            omega_rad_s,
            p_m: Vector3::new(nan, nan, z_m),
            v_m_s: Vector3::new(nan, nan, zdot_m_s),
        }
    }
}

/// What a law measures, taken from the canonical measurement: the one constructor of each
/// measurement type (it reads exactly the fields its type has).
pub trait Sensed<T>: Copy {
    /// The part of `m` this type holds.
    fn sensed(m: &Measurement<T>) -> Self;
}

impl<T: Scalar + Copy> Sensed<T> for OutputMeasurement<T> {
    #[inline(always)]
    fn sensed(m: &Measurement<T>) -> Self {
        OutputMeasurement {
            q: m.q,
            z_m: m.p_m.z,
        }
    }
}

impl<T: Scalar + Copy> Sensed<T> for FullStateMeasurement<T> {
    #[inline(always)]
    fn sensed(m: &Measurement<T>) -> Self {
        FullStateMeasurement {
            q: m.q,
            omega_rad_s: m.omega_rad_s,
            z_m: m.p_m.z,
            zdot_m_s: m.v_m_s.z,
        }
    }
}

impl<T: Scalar + Copy> Sensed<T> for FullPoseMeasurement<T> {
    #[inline(always)]
    fn sensed(m: &Measurement<T>) -> Self {
        *m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_type_takes_its_own_fields_of_the_measurement() {
        let m = Measurement {
            q: Quat::new(0.6, 0.0, 0.8, 0.0),
            omega_rad_s: Vector3::new(1.0, 2.0, 3.0),
            p_m: Vector3::new(4.0, 5.0, 6.0),
            v_m_s: Vector3::new(7.0, 8.0, 9.0),
        };
        let o = OutputMeasurement::sensed(&m);
        assert_eq!((o.q, o.z_m), (m.q, 6.0));
        let f = FullStateMeasurement::sensed(&m);
        assert_eq!(
            (f.q, f.omega_rad_s, f.z_m, f.zdot_m_s),
            (m.q, m.omega_rad_s, 6.0, 9.0)
        );
        assert_eq!(FullPoseMeasurement::sensed(&m), m);
    }

    #[test]
    fn an_attitude_measurement_leaves_the_horizontal_pose_unknown() {
        let q = Quat::new(0.6, 0.0, 0.8, 0.0);
        let m = Measurement::attitude_altitude(q, Vector3::new(1.0, 2.0, 3.0), 6.0, 9.0);
        assert_eq!(
            (m.q, m.omega_rad_s, m.p_m.z, m.v_m_s.z),
            (q, Vector3::new(1.0, 2.0, 3.0), 6.0, 9.0)
        );
        assert!(
            [m.p_m.x, m.p_m.y, m.v_m_s.x, m.v_m_s.y]
                .iter()
                .all(|v: &f64| v.is_nan())
        );
        // What an attitude law's types take of it is exactly what was given.
        let f = FullStateMeasurement::sensed(&m);
        assert_eq!((f.z_m, f.zdot_m_s), (6.0, 9.0));
    }
}
