//! Reading and overriding scenarios (validating: `validate`; building: `build`).

use nalgebra::SMatrix;
use quadctl_core::ofb::{NN_HIDDEN, NN_INPUTS};

use crate::config::Scenario;
use crate::error::ConfigError;
use crate::keypath::Override;

/// The nominal gravity the controller's feed-forward `m̂ g` uses (m/s²).
pub use quadctl_core::defaults::NOMINAL_G_M_S2;

/// The `V̄` the presets use (R6), embedded from `presets/data/xian2015_vbar.csv`.
pub const XIAN2015_VBAR_CSV: &str = include_str!("../../presets/data/xian2015_vbar.csv");

/// Parses an 11×10 `V̄` from CSV text (row i = NN input i).
pub fn parse_vbar(csv: &str) -> Result<SMatrix<f64, NN_INPUTS, NN_HIDDEN>, ConfigError> {
    let mut m = SMatrix::<f64, NN_INPUTS, NN_HIDDEN>::zeros();
    let rows: Vec<&str> = csv
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    if rows.len() != NN_INPUTS {
        return Err(ConfigError::invalid(
            "controller.vbar",
            rows.len(),
            format!("V̄ needs {NN_INPUTS} rows"),
        ));
    }
    for (i, line) in rows.iter().enumerate() {
        let vals: Vec<&str> = line.split(',').collect();
        if vals.len() != NN_HIDDEN {
            return Err(ConfigError::invalid(
                format!("controller.vbar row {}", i + 1),
                vals.len(),
                format!("V̄ needs {NN_HIDDEN} columns"),
            ));
        }
        for (j, v) in vals.iter().enumerate() {
            m[(i, j)] = v.trim().parse::<f64>().map_err(|e| {
                ConfigError::invalid(format!("controller.vbar[{i}][{j}]"), v, e.to_string())
            })?;
        }
    }
    Ok(m)
}

/// The shipped `V̄`, parsed once.
pub(super) fn xian2015_vbar() -> Result<SMatrix<f64, NN_INPUTS, NN_HIDDEN>, ConfigError> {
    type Vbar = SMatrix<f64, NN_INPUTS, NN_HIDDEN>;
    static VBAR: std::sync::OnceLock<Result<Vbar, ConfigError>> = std::sync::OnceLock::new();
    VBAR.get_or_init(|| parse_vbar(XIAN2015_VBAR_CSV)).clone()
}

impl Scenario {
    /// Parses TOML text, then applies `--set key=value` overrides (dotted keys, TOML values; a
    /// value that is not valid TOML is taken as a string).
    pub fn from_toml_with(text: &str, overrides: &[String]) -> Result<Self, ConfigError> {
        let table = parse_table(text)?;
        Self::from_table_with(&table, &Override::parse_all(overrides)?)
    }

    /// A copy of a parsed table with typed overrides applied, deserialised (campaigns parse their
    /// base once and apply each run's draws to a copy).
    pub fn from_table_with(
        base: &toml::Table,
        overrides: &[Override],
    ) -> Result<Self, ConfigError> {
        let mut table = base.clone();
        for o in overrides {
            o.apply(&mut table)?;
        }
        fill_from_vehicle(&mut table)?;
        // The `[controller]` table is read in two steps (its `kind` first): its own typed error
        // carries the inner path, which serde's reports only as `controller`, so keep the table
        // (only it, not the whole scenario) to take that error from.
        let doc = toml::Value::Table(table);
        let e = match serde_path_to_error::deserialize(doc.clone()) {
            Ok(s) => return Ok(s),
            Err(e) => e,
        };
        let path = e.path().to_string();
        if path == "controller"
            && let Some(c) = doc.get("controller").cloned()
            && let Err(inner) = crate::config::ControllerConfig::from_value(c)
        {
            return Err(inner);
        }
        let message = e.into_inner().message().trim().to_string();
        // An empty file, or whole tables missing: said as such, before any field inside them.
        if let toml::Value::Table(t) = &doc
            && let Some(err) = crate::config::diagnose::missing_tables(
                t,
                &crate::config::diagnose::SCENARIO_REQUIRED,
                "scenario",
            )
        {
            return Err(err);
        }
        Err(crate::config::diagnose::at(&path, &message, Some(&doc)))
    }

    /// Parses a scenario from TOML text (no overrides, values unchecked: see
    /// [`Scenario::validate`]).
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        Self::from_toml_with(text, &[])
    }

    /// The scenario as TOML (the exact config a run used).
    pub fn to_toml(&self) -> String {
        crate::text::compact_toml_floats(
            &toml::to_string(self).expect("a scenario always serialises"),
        )
    }
}

/// Writes a named or inline `vehicle` into the `[plant]` and `[actuators]` keys the table does
/// not set itself (the scenario's own keys and `--set` win).
fn fill_from_vehicle(table: &mut toml::Table) -> Result<(), ConfigError> {
    let Some(v) = table.get("vehicle") else {
        return Ok(());
    };
    // A table is read as a vehicle, so that an error names its key (`vehicle.mass_kg`).
    let r = match v {
        toml::Value::Table(_) => crate::vehicle::VehicleRef::Inline(Box::new(
            serde_path_to_error::deserialize(v.clone()).map_err(|e| {
                let path = e.path().to_string();
                ConfigError::Parse(format!(
                    "at `vehicle.{path}`: {}",
                    e.into_inner().message().trim()
                ))
            })?,
        )),
        _ => serde_path_to_error::deserialize(v.clone()).map_err(|e| {
            let inner = e.path().to_string();
            let path = if inner == "." {
                "vehicle".to_string()
            } else {
                format!("vehicle.{inner}")
            };
            ConfigError::Parse(format!(
                "at `{path}`: {} (a built-in name, or a [vehicle] table)",
                e.into_inner().message().trim()
            ))
        })?,
    };
    let v = r.resolve()?;
    for (section, key, value) in v.table_defaults() {
        let entry = table
            .entry(section)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let toml::Value::Table(t) = entry else {
            return Err(ConfigError::Parse(format!(
                "at `{section}`: expected a table"
            )));
        };
        if let Some(value) = value
            && !t.contains_key(key)
        {
            t.insert(key.to_string(), value);
        }
    }
    Ok(())
}
/// Plant steps of `step_s` in one period of `rate_hz` (a controller tick, a recorded sample),
/// before rounding: the one place that ratio is taken.
pub fn steps_per_period(rate_hz: f64, step_s: f64) -> f64 {
    1.0 / (rate_hz * step_s)
}
/// Parses scenario TOML text into a table.
pub fn parse_table(text: &str) -> Result<toml::Table, ConfigError> {
    text.parse()
        .map_err(|e: toml::de::Error| ConfigError::Parse(e.to_string()))
}
