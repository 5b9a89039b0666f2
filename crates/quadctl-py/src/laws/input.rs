//! What a law's `step` reads: the `measurement` and `reference` dicts, checked key by key
//! (missing, not a number, not finite, not a unit quaternion, a velocity given to an
//! output-feedback law), into the law's own input type through the sensor boundary
//! (`quadctl_core::measurement`).

use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use quadctl_core::baseline::se3::Se3Input;
use quadctl_core::baseline::{FullReference, FullStateInput, FullStateMeasurement};
use quadctl_core::measurement::Measurement;
use quadctl_core::ofb::{OfbInput, OutputMeasurement, TrackingReference};
use quadctl_core::position::{FlatSample, PositionInput};
use quadctl_core::scalar::c;
use quadctl_core::{Quat, Real};

use crate::convert::error;

/// How far from 1 the norm of a given quaternion may be.
const UNIT_TOL: f64 = 1e-6;

pub(super) fn input_error(msg: impl Into<String>) -> PyErr {
    error("InputError", msg)
}

/// The fields of one input dict: refuses keys it does not know, by name.
pub(super) struct Fields<'a, 'py> {
    d: &'a Bound<'py, PyDict>,
    what: &'static str,
}

impl<'py> Fields<'_, 'py> {
    pub(super) fn new<'a>(
        d: &'a Bound<'py, PyAny>,
        what: &'static str,
        allowed: &[&str],
        law: &str,
        no_velocity: bool,
    ) -> PyResult<Fields<'a, 'py>> {
        let d = d
            .cast::<PyDict>()
            .map_err(|_| input_error(format!("{what}: expected a dict")))?;
        for k in d.keys() {
            let k: String = k
                .cast::<PyString>()
                .map_err(|_| input_error(format!("{what}: keys must be str")))?
                .to_string();
            if allowed.contains(&k.as_str()) {
                continue;
            }
            let velocity = ["omega", "v", "zdot", "w", "x_dot"].contains(&k.as_str());
            return Err(input_error(if no_velocity && velocity {
                format!(
                    "{what}: `{k}` is not an input of {law}: it is an output-feedback law and \
                     measures {} only (no velocity)",
                    allowed.join(", ")
                )
            } else {
                format!(
                    "{what}: unknown key `{k}` for {law} (expected: {})",
                    allowed.join(", ")
                )
            }));
        }
        Ok(Fields { d, what })
    }

    fn item(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.d.get_item(key)
    }

    fn scalar(&self, key: &str) -> PyResult<f64> {
        self.scalar_or(key, None)
    }

    fn scalar_or(&self, key: &str, default: Option<f64>) -> PyResult<f64> {
        let Some(v) = self.item(key)? else {
            return default.ok_or_else(|| input_error(format!("{}: missing `{key}`", self.what)));
        };
        let x: f64 = v
            .extract()
            .map_err(|_| input_error(format!("{}: `{key}` must be a number", self.what)))?;
        if !x.is_finite() {
            return Err(input_error(format!(
                "{}: `{key}` = {x} is not finite",
                self.what
            )));
        }
        Ok(x)
    }

    fn array<const N: usize>(&self, key: &str, default: Option<[f64; N]>) -> PyResult<[f64; N]> {
        let Some(v) = self.item(key)? else {
            return default.ok_or_else(|| input_error(format!("{}: missing `{key}`", self.what)));
        };
        let xs: Vec<f64> = v.extract().map_err(|_| {
            input_error(format!(
                "{}: `{key}` must be a sequence of {N} numbers",
                self.what
            ))
        })?;
        let xs: [f64; N] = xs.as_slice().try_into().map_err(|_| {
            input_error(format!(
                "{}: `{key}` has {} values, expected {N}",
                self.what,
                xs.len()
            ))
        })?;
        if let Some(x) = xs.iter().find(|x| !x.is_finite()) {
            return Err(input_error(format!(
                "{}: `{key}` holds {x}, not finite",
                self.what
            )));
        }
        Ok(xs)
    }

    fn vec3<T: Real>(&self, key: &str, default: Option<[f64; 3]>) -> PyResult<Vector3<T>> {
        let v = self.array::<3>(key, default)?;
        Ok(Vector3::new(c(v[0]), c(v[1]), c(v[2])))
    }

    /// A unit quaternion, scalar first, world → body (the paper's (3)).
    fn quat<T: Real>(&self, key: &str) -> PyResult<Quat<T>> {
        let q = self.array::<4>(key, None)?;
        let n = q.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (n - 1.0).abs() > UNIT_TOL {
            return Err(input_error(format!(
                "{}: `{key}` has norm {n:.9}, not a unit quaternion (scalar first [w, x, y, z]; \
                 tolerance {UNIT_TOL:.0e})",
                self.what
            )));
        }
        Ok(Quat::new(c(q[0]), c(q[1]), c(q[2]), c(q[3])))
    }
}

/// An input a law reads, from the `measurement` and `reference` dicts of `step`.
pub(super) trait PyInput<T>: Sized {
    /// The keys of the measurement (all required).
    const MEAS: &'static [&'static str];
    /// The keys of the reference (those with a default may be left out).
    const REF: &'static [&'static str];
    /// Output feedback: a velocity key is refused as such.
    const OUTPUT_ONLY: bool = false;
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self>;
}

fn attitude_reference<T: Real>(r: &Fields<'_, '_>) -> PyResult<TrackingReference<T>> {
    Ok(TrackingReference {
        q_d: r.quat("q_d")?,
        omega_d_rad_s: r.vec3("omega_d", None)?,
        omega_d_dot_rad_s2: r.vec3("omega_d_dot", None)?,
        z_d_m: c(r.scalar("z_d")?),
    })
}

/// The flat output: `p` required, its derivatives and the yaw's zero when left out (a set-point).
fn flat<T: Real>(r: &Fields<'_, '_>) -> PyResult<FlatSample<T>> {
    let z = Some([0.0; 3]);
    Ok(FlatSample {
        p_m: r.vec3("p", None)?,
        v_m_s: r.vec3("v", z)?,
        a_m_s2: r.vec3("a", z)?,
        j_m_s3: r.vec3("j", z)?,
        s_m_s4: r.vec3("s", z)?,
        yaw_rad: c(r.scalar_or("yaw", Some(0.0))?),
        yaw_rate_rad_s: c(r.scalar_or("yaw_rate", Some(0.0))?),
        yaw_acc_rad_s2: c(r.scalar_or("yaw_acc", Some(0.0))?),
    })
}

const FLAT: &[&str] = &["p", "v", "a", "j", "s", "yaw", "yaw_rate", "yaw_acc"];

/// The canonical measurement from the keys an input declares, read in their order (`z` and
/// `zdot` are the third components of the position and the velocity); what the input does not
/// declare is NaN, and its one constructor (`quadctl_core::measurement`) does not read it.
fn measurement<T: Real>(m: &Fields<'_, '_>, keys: &[&str]) -> PyResult<Measurement<T>> {
    let nan = Vector3::repeat(c::<T>(f64::NAN));
    let mut out = Measurement {
        q: Quat::new(nan.x, nan.x, nan.x, nan.x),
        omega_rad_s: nan,
        p_m: nan,
        v_m_s: nan,
    };
    for key in keys {
        match *key {
            "q" => out.q = m.quat("q")?,
            "omega" => out.omega_rad_s = m.vec3("omega", None)?,
            "z" => out.p_m.z = c(m.scalar("z")?),
            "zdot" => out.v_m_s.z = c(m.scalar("zdot")?),
            "p" => out.p_m = m.vec3("p", None)?,
            "v" => out.v_m_s = m.vec3("v", None)?,
            other => {
                return Err(input_error(format!(
                    "internal: no measurement key `{other}`"
                )));
            }
        }
    }
    Ok(out)
}

impl<T: Real> PyInput<T> for OfbInput<T> {
    const MEAS: &'static [&'static str] = &["q", "z"];
    const REF: &'static [&'static str] = &["q_d", "omega_d", "omega_d_dot", "z_d"];
    const OUTPUT_ONLY: bool = true;
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self> {
        let meas = measurement(m, Self::MEAS)?;
        Ok(OfbInput::new(&meas, attitude_reference(r)?))
    }
}

impl<T: Real> PyInput<T> for FullStateInput<T> {
    const MEAS: &'static [&'static str] = &["q", "omega", "z", "zdot"];
    const REF: &'static [&'static str] =
        &["q_d", "omega_d", "omega_d_dot", "z_d", "zdot_d", "zddot_d"];
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self> {
        let a = attitude_reference::<T>(r)?;
        let meas = measurement(m, Self::MEAS)?;
        Ok(FullStateInput::new(
            &meas,
            FullReference {
                q_d: a.q_d,
                omega_d_rad_s: a.omega_d_rad_s,
                omega_d_dot_rad_s2: a.omega_d_dot_rad_s2,
                z_d_m: a.z_d_m,
                zdot_d_m_s: c(r.scalar("zdot_d")?),
                zddot_d_m_s2: c(r.scalar("zddot_d")?),
            },
        ))
    }
}

/// The paper's law in the position loop: `p` and `q` measured (`z` is `p[2]`), no velocity.
impl<T: Real> PyInput<T> for PositionInput<T, OutputMeasurement<T>> {
    const MEAS: &'static [&'static str] = &["p", "q"];
    const REF: &'static [&'static str] = FLAT;
    const OUTPUT_ONLY: bool = true;
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self> {
        let meas = measurement(m, Self::MEAS)?;
        Ok(PositionInput::new(&meas, flat(r)?))
    }
}

/// A full-state attitude law in the position loop: `p`, `q`, `omega`, `zdot` (`z` is `p[2]`).
impl<T: Real> PyInput<T> for PositionInput<T, FullStateMeasurement<T>> {
    const MEAS: &'static [&'static str] = &["p", "q", "omega", "zdot"];
    const REF: &'static [&'static str] = FLAT;
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self> {
        let meas = measurement(m, Self::MEAS)?;
        Ok(PositionInput::new(&meas, flat(r)?))
    }
}

impl<T: Real> PyInput<T> for Se3Input<T> {
    const MEAS: &'static [&'static str] = &["q", "omega", "p", "v"];
    const REF: &'static [&'static str] = FLAT;
    fn parse(m: &Fields<'_, '_>, r: &Fields<'_, '_>) -> PyResult<Self> {
        let meas = measurement(m, Self::MEAS)?;
        Ok(Se3Input::new(&meas, flat(r)?))
    }
}
