//! One-parameter sweeps: the same scenario run at several values of any config key.

use rayon::prelude::*;

use crate::analysis::{Metrics, simulate_one};
use crate::config::Scenario;
use crate::error::ConfigError;
use crate::keypath::{KeyPath, Override, value_of};
use crate::scenario::parse_table;

/// One point of a sweep.
#[derive(Clone, Debug)]
pub struct SweepPoint {
    /// The value as given (TOML text).
    pub value: String,
    /// The value as a number, when it is one (for plots).
    pub x: Option<f64>,
    /// The scenario run at this point (base with the swept key set).
    pub scenario: Scenario,
    /// Its metrics.
    pub metrics: Metrics,
}

/// Parses `key=v1,v2,…` (values are TOML; commas inside `[…]` or `{…}` do not split).
pub fn parse_param(spec: &str) -> Result<(String, Vec<String>), ConfigError> {
    let bad = |reason: &str| ConfigError::Flag {
        flag: "--param",
        value: spec.to_string(),
        reason: reason.to_string(),
    };
    let (key, list) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected key=v1,v2,…"))?;
    let mut values = Vec::new();
    let (mut depth, mut cur) = (0i32, String::new());
    for ch in list.chars() {
        match ch {
            '[' | '{' => depth += 1,
            ']' | '}' => depth -= 1,
            _ => {}
        }
        if ch == ',' && depth == 0 {
            values.push(std::mem::take(&mut cur).trim().to_string());
        } else {
            cur.push(ch);
        }
    }
    values.push(cur.trim().to_string());
    if key.trim().is_empty() || values.iter().any(String::is_empty) {
        return Err(bad("empty key or value"));
    }
    // The same point twice would be flown twice and printed as two rows.
    let same = |a: &str, b: &str| {
        a == b || matches!((a.parse::<f64>(), b.parse::<f64>()), (Ok(x), Ok(y)) if x == y)
    };
    for (i, v) in values.iter().enumerate() {
        if let Some(w) = values[..i].iter().find(|w| same(w, v)) {
            return Err(bad(&format!(
                "the value `{v}` is given twice{}: give each point once",
                if w == v {
                    String::new()
                } else {
                    format!(" (as `{w}`)")
                }
            )));
        }
    }
    Ok((key.trim().to_string(), values))
}

/// Builds every point's scenario (so all are validated, once, before anything runs), then runs
/// them in parallel.
pub fn sweep(
    text: &str,
    base: &[String],
    key: &str,
    values: &[String],
) -> Result<Vec<SweepPoint>, ConfigError> {
    let table = parse_table(text)?;
    let base = Override::parse_all(base)?;
    let key = KeyPath::parse(key).map_err(|reason| ConfigError::Flag {
        flag: "--param",
        value: key.to_string(),
        reason,
    })?;
    // The swept key's values are the sweep's: a --set of it would be dropped at every point.
    // The key itself or a part of it (`controller.k1[0]` of a swept `controller.k1`).
    let inside = |k: &str| {
        k.strip_prefix(key.as_str())
            .is_some_and(|r| r.is_empty() || r.starts_with('[') || r.starts_with('.'))
    };
    if let Some(o) = base.iter().find(|o| inside(o.key.as_str())) {
        return Err(ConfigError::Flag {
            flag: "--set",
            value: format!(
                "{}={}",
                o.key.as_str(),
                crate::text::quoted(&o.value.to_string())
            ),
            reason: format!(
                "`{}` {} the swept key: its values come from --param, so this --set would be ignored at every point",
                o.key.as_str(),
                if o.key.as_str() == key.as_str() {
                    "is".to_string()
                } else {
                    format!("lies inside `{}`,", key.as_str())
                }
            ),
        });
    }
    let scenarios = values
        .iter()
        .map(|v| {
            let mut set = base.clone();
            set.push(Override::new(key.clone(), value_of(v)));
            let sc = Scenario::from_table_with(&table, &set).map_err(|e| match e {
                // A new `kind` keeps the table's other keys, the old law's gains: say so.
                ConfigError::Parse(m)
                    if key.as_str() == "controller.kind" && m.contains("at `controller.") =>
                {
                    ConfigError::Parse(format!(
                        "{m}; sweeping controller.kind keeps the other [controller] keys, the gains of the scenario's law: compare laws with `quadctl compare --controllers KIND,…` instead"
                    ))
                }
                e => e,
            })?;
            let sim = sc.build()?;
            Ok((v.clone(), sc, sim))
        })
        .collect::<Result<Vec<_>, ConfigError>>()?;
    // A point's series lives while it flies: one per thread at once.
    crate::record::check_held(
        scenarios.iter().map(|(_, sc, sim)| (sc, sim)),
        rayon::current_num_threads(),
    )?;
    Ok(scenarios
        .into_par_iter()
        .map(|(value, scenario, sim)| {
            let r = simulate_one(&scenario, &sim);
            SweepPoint {
                x: value.parse().ok(),
                value,
                scenario,
                metrics: r.metrics,
            }
        })
        .collect())
}
