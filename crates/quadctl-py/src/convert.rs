//! Python values to TOML, scenario sources to scenarios, and quadctl's errors to the exceptions
//! of `quadctl.errors`.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use quadctl_sim::config::Scenario;
use quadctl_sim::front::{self, Source, What};
use quadctl_sim::transfer::VehicleScaling;
use quadctl_sim::vehicle::VehicleConfig;

/// A `quadctl.errors` exception of class `name` with `msg`.
pub(crate) fn error(name: &str, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| {
        match py
            .import("quadctl.errors")
            .and_then(|m| m.getattr(name))
            .and_then(|cls| cls.call1((msg.clone(),)))
        {
            Ok(e) => PyErr::from_value(e),
            // The package is not importable (the module used on its own): a plain ValueError.
            Err(_) => pyo3::exceptions::PyValueError::new_err(msg),
        }
    })
}

/// A scenario or campaign that cannot be read or is invalid.
pub(crate) fn config_error(e: impl std::fmt::Display) -> PyErr {
    error("ConfigError", e.to_string())
}

/// A Python value as TOML: dict, list/tuple, bool, int, float, str; a numpy array or scalar
/// through its `tolist()`.
pub(crate) fn to_toml(v: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(v.extract().map_err(|_| {
            config_error(format!("`{at}`: integer out of the 64-bit range"))
        })?));
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        return Ok(toml::Value::Table(to_table(d, at)?));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, e) in v.try_iter()?.enumerate() {
            out.push(to_toml(&e?, &format!("{at}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    if v.hasattr("tolist")? {
        return to_toml(&v.call_method0("tolist")?, at);
    }
    Err(config_error(format!(
        "`{at}`: a {} is not a TOML value (use dict, list, bool, int, float or str)",
        v.get_type().name()?
    )))
}

/// A dict with string keys as a TOML table.
pub(crate) fn to_table(d: &Bound<'_, PyDict>, at: &str) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let k: String = k
            .extract()
            .map_err(|_| config_error(format!("`{at}`: keys must be str")))?;
        let path = if at.is_empty() {
            k.clone()
        } else {
            format!("{at}.{k}")
        };
        t.insert(k, to_toml(&v, &path)?);
    }
    Ok(t)
}

/// `set=`: a dict `{key: value}` (values as Python values) or a list of `"key=value"` strings
/// (values as TOML, as `--set`).
pub(crate) fn overrides(set: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(set) = set else {
        return Ok(Vec::new());
    };
    if set.is_none() {
        return Ok(Vec::new());
    }
    if let Ok(d) = set.cast::<PyDict>() {
        let mut out = Vec::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| config_error("set: keys must be str key paths"))?;
            out.push(format!("{k}={}", to_toml(&v, &k)?));
        }
        return Ok(out);
    }
    if set.is_instance_of::<PyString>() {
        return Err(config_error(
            "set: give a dict {key: value} or a list of \"key=value\" strings, not one str",
        ));
    }
    set.extract::<Vec<String>>().map_err(|_| {
        config_error("set: give a dict {key: value} or a list of \"key=value\" strings")
    })
}

/// A path-like or str argument as a str (`os.fspath`).
fn fspath(v: &Bound<'_, PyAny>) -> PyResult<Option<String>> {
    if v.is_instance_of::<PyString>() {
        return Ok(Some(v.extract()?));
    }
    if v.hasattr("__fspath__")? {
        return Ok(Some(v.call_method0("__fspath__")?.extract()?));
    }
    Ok(None)
}

/// A preset name of `what`, a TOML file path ([`front::source`]), or a dict (its TOML text).
pub(crate) fn source(v: &Bound<'_, PyAny>, what: What) -> PyResult<Source> {
    if let Ok(d) = v.cast::<PyDict>() {
        let t = to_table(d, "")?;
        return Ok(Source {
            text: toml::to_string(&t).map_err(config_error)?,
            dir: std::path::PathBuf::new(),
            label: format!("<{} dict>", what.name()),
        });
    }
    let Some(spec) = fspath(v)? else {
        return Err(config_error(format!(
            "a {w} is a preset name, a TOML file path or a dict, not a {}",
            v.get_type().name()?,
            w = what.name()
        )));
    };
    front::source(&spec, what).map_err(config_error)
}

/// A vehicle: a built-in name, a vehicle file, or a dict.
pub(crate) fn vehicle_of(v: &Bound<'_, PyAny>) -> PyResult<VehicleConfig> {
    front::vehicle_from(&source(v, What::Vehicle)?).map_err(config_error)
}

/// `vehicle_scaling=`: `"similar"` (default) or `"none"`.
pub(crate) fn scaling_of(s: &str) -> PyResult<VehicleScaling> {
    match s {
        "similar" => Ok(VehicleScaling::Similar),
        "none" => Ok(VehicleScaling::None),
        other => Err(config_error(format!(
            "vehicle_scaling = `{other}`: expected \"similar\" or \"none\""
        ))),
    }
}

/// Loads a scenario as `quadctl run` does ([`front::load_scenario`]): the source with `set`
/// applied, validated, then moved onto `vehicle` (if any) and validated again.
pub(crate) fn scenario(
    spec: &Bound<'_, PyAny>,
    set: Option<&Bound<'_, PyAny>>,
    vehicle: Option<&Bound<'_, PyAny>>,
    vehicle_scaling: &str,
) -> PyResult<Scenario> {
    let src = source(spec, What::Scenario)?;
    let set = overrides(set)?;
    let scaling = scaling_of(vehicle_scaling)?;
    let v = match vehicle.filter(|v| !v.is_none()) {
        Some(v) => Some(vehicle_of(v)?),
        None => None,
    };
    front::load_scenario(&src, &set, v.as_ref(), scaling).map_err(config_error)
}
