//! Typed config keys and overrides: a dotted key (`disturbance.torque_nm[0].amplitude`) is parsed
//! once into a [`KeyPath`]; an [`Override`] pairs it with a TOML value and is applied to a parsed
//! scenario table without formatting or re-parsing text.

use core::fmt;

use crate::error::ConfigError;

/// One segment of a key: a table entry, optionally indexed (`torque_nm[0]`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Segment {
    /// The table key (`torque_nm`).
    pub name: String,
    /// The array index after it (`[0]`), if any.
    pub index: Option<usize>,
}

/// A dotted config key, parsed once.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct KeyPath {
    text: String,
    segments: Vec<Segment>,
}

/// The longest key path accepted (the longest of a scenario is about 40 characters).
pub const MAX_KEY_CHARS: usize = 256;

impl KeyPath {
    /// Parses `a.b[i].c`; the error is the reason (`empty key segment`, `bad index in …`).
    pub fn parse(key: &str) -> Result<Self, String> {
        let key = key.trim();
        if key.is_empty() {
            return Err("empty key segment".into());
        }
        let n = key.chars().count();
        if n > MAX_KEY_CHARS {
            return Err(format!(
                "the key has {n} characters (at most {MAX_KEY_CHARS}; no key of a scenario is near that long)"
            ));
        }
        let segments = key
            .split('.')
            .map(|part| {
                if part.is_empty() {
                    return Err("empty key segment".to_string());
                }
                match part.split_once('[') {
                    None => Ok(Segment {
                        name: part.to_string(),
                        index: None,
                    }),
                    Some((name, rest)) => rest
                        .strip_suffix(']')
                        .and_then(|r| r.parse::<usize>().ok())
                        .map(|i| Segment {
                            name: name.to_string(),
                            index: Some(i),
                        })
                        .ok_or_else(|| format!("bad index in `{part}`")),
                }
            })
            .collect::<Result<_, _>>()?;
        Ok(Self {
            text: key.to_string(),
            segments,
        })
    }

    /// The key as written.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Whether `a` and `b` name the same value or one holds the other (`controller.k1` and
    /// `controller.k1[0]`, `reference` and `reference.path`): setting both, the later replaces
    /// (part of) the earlier.
    ///
    /// ```
    /// use quadctl_sim::keypath::KeyPath;
    /// assert!(KeyPath::overlap("controller.k1", "controller.k1[0]"));
    /// assert!(KeyPath::overlap("reference.path", "reference"));
    /// assert!(!KeyPath::overlap("controller.k1", "controller.k1z_n"));
    /// ```
    pub fn overlap(a: &str, b: &str) -> bool {
        let (a, b) = (a.trim(), b.trim());
        let within = |a: &str, b: &str| {
            b.strip_prefix(a)
                .is_some_and(|r| r.is_empty() || r.starts_with('[') || r.starts_with('.'))
        };
        within(a, b) || within(b, a)
    }

    /// The segments, outermost first.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// The column name of element `i` of the value at this key (`key[i]`).
    pub fn element(&self, i: usize) -> String {
        format!("{}[{i}]", self.text)
    }

    /// The value at this key, borrowed (no copy of the table).
    pub fn get<'a>(&self, table: &'a toml::Table) -> Result<&'a toml::Value, String> {
        let mut cur = table;
        let last = self.segments.len() - 1;
        for (k, s) in self.segments.iter().enumerate() {
            let entry = cur
                .get(&s.name)
                .ok_or_else(|| format!("no key `{}`", s.name))?;
            let v = match s.index {
                None => entry,
                Some(i) => {
                    let arr = entry
                        .as_array()
                        .ok_or_else(|| format!("`{}` is not an array", s.name))?;
                    arr.get(i).ok_or_else(|| {
                        format!(
                            "`{}[{i}]`: index out of range (length {})",
                            s.name,
                            arr.len()
                        )
                    })?
                }
            };
            if k == last {
                return Ok(v);
            }
            cur = v
                .as_table()
                .ok_or_else(|| format!("`{}` is not a table", self.part(k)))?;
        }
        unreachable!("a key has at least one segment")
    }

    /// Sets the value at this key, creating missing tables on the way (and the last entry when it
    /// is not indexed); an index must exist.
    pub fn set(&self, table: &mut toml::Table, value: toml::Value) -> Result<(), String> {
        let mut cur = table;
        let last = self.segments.len() - 1;
        for (k, s) in self.segments.iter().enumerate() {
            let at_end = k == last;
            let entry = if !at_end || s.index.is_none() {
                cur.entry(s.name.clone()).or_insert_with(|| {
                    if at_end {
                        toml::Value::Boolean(false)
                    } else {
                        toml::Value::Table(toml::Table::new())
                    }
                })
            } else {
                cur.get_mut(&s.name)
                    .ok_or_else(|| format!("no key `{}`", s.name))?
            };
            let v = match s.index {
                None => entry,
                Some(i) => {
                    let arr = entry
                        .as_array_mut()
                        .ok_or_else(|| format!("`{}` is not an array", s.name))?;
                    let n = arr.len();
                    arr.get_mut(i).ok_or_else(|| {
                        format!("`{}[{i}]`: index out of range (length {n})", s.name)
                    })?
                }
            };
            if at_end {
                *v = value;
                return Ok(());
            }
            cur = v
                .as_table_mut()
                .ok_or_else(|| format!("`{}` is not a table", self.part(k)))?;
        }
        unreachable!("a key has at least one segment")
    }

    /// Segment `k` as written (`name` or `name[i]`).
    fn part(&self, k: usize) -> String {
        let s = &self.segments[k];
        match s.index {
            None => s.name.clone(),
            Some(i) => format!("{}[{i}]", s.name),
        }
    }
}

impl fmt::Display for KeyPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.text)
    }
}

/// `key = value`: a typed assignment to a scenario key.
///
/// ```
/// use quadctl_sim::disturbance::Signal;
/// use quadctl_sim::{KeyPath, Override, Scenario, presets};
///
/// // A `--set` string: a dotted key with an index, and a TOML value.
/// let o: Override = "disturbance.torque_nm[0].amplitude=0.5".parse()?;
/// let seg = o.key.segments();
/// assert_eq!(seg.len(), 3);
/// assert_eq!((seg[1].name.as_str(), seg[1].index), ("torque_nm", Some(0)));
/// assert_eq!(o.value.as_float(), Some(0.5));
///
/// // Text that is not valid TOML is taken as a string.
/// let o = Override::parse("controller.attitude_filter_init=rf-zero")?;
/// assert_eq!(o.value.as_str(), Some("rf-zero"));
///
/// // Applied to a scenario.
/// let text = presets::text("xian2015").expect("an embedded preset");
/// let sc = Scenario::from_toml_with(text, &["disturbance.torque_nm[0].amplitude=0.5".into()])?;
/// assert!(matches!(sc.disturbance.torque_nm[0], Signal::Sinusoid { amplitude: 0.5, .. }));
///
/// // Malformed assignments and keys.
/// assert!(Override::parse("sim.t_final_s").is_err()); // no `=`
/// assert!(KeyPath::parse("sim..t_final_s").is_err());
/// assert!(KeyPath::parse("disturbance.torque_nm[x]").is_err());
/// # Ok::<(), quadctl_sim::ConfigError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Override {
    /// The key assigned.
    pub key: KeyPath,
    /// The value assigned.
    pub value: toml::Value,
}

impl Override {
    /// `key = value`.
    pub fn new(key: KeyPath, value: impl Into<toml::Value>) -> Self {
        Self {
            key,
            value: value.into(),
        }
    }

    /// The key text of an assignment `key.path=value`, trimmed, split where [`Override::parse`]
    /// splits it (the whole text when it has no `=`).
    pub fn key_of(assignment: &str) -> &str {
        assignment
            .split_once('=')
            .map_or(assignment, |(k, _)| k)
            .trim()
    }

    /// Parses `key.path=value` (`--set`): the value is TOML; text that is not valid TOML is
    /// taken as a string.
    pub fn parse(assignment: &str) -> Result<Self, ConfigError> {
        let bad = |reason: String| ConfigError::Override {
            assignment: assignment.to_string(),
            reason,
        };
        let (key, raw) = assignment
            .split_once('=')
            .ok_or_else(|| bad("expected key=value".into()))?;
        let key = KeyPath::parse(key).map_err(bad)?;
        // `7\nfoo=1` is valid TOML for two keys: the second would be dropped without a word.
        if let Ok(t) = format!("v = {}", raw.trim()).parse::<toml::Table>()
            && let Some(other) = t.keys().find(|k| *k != "v")
        {
            return Err(bad(format!(
                "the value holds another assignment (`{other}`): give one KEY=VALUE per --set"
            )));
        }
        let value = value_of(raw);
        // A number TOML cannot hold (`1e309`) would become a string, then "invalid type".
        if value.is_str()
            && raw.trim().parse::<f64>().is_ok_and(|x| !x.is_finite())
            && !["inf", "nan"].iter().any(|w| {
                raw.trim()
                    .trim_start_matches(['+', '-'])
                    .eq_ignore_ascii_case(w)
            })
        {
            return Err(bad(format!(
                "`{}` is beyond the range of a 64-bit float (magnitude at most 1.797e308)",
                raw.trim()
            )));
        }
        // An integer beyond TOML's (signed 64-bit) would become a string too.
        let digits = raw.trim().trim_start_matches(['+', '-']);
        if value.is_str() && !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad(format!(
                "`{}` is beyond the range of an integer here (TOML integers are signed 64-bit: magnitude at most 9223372036854775807); write it as a float (`{}.0`) where a real number is meant",
                crate::text::quoted(raw.trim()),
                crate::text::quoted(raw.trim())
            )));
        }
        Ok(Self { key, value })
    }

    /// Parses every assignment.
    pub fn parse_all(assignments: &[String]) -> Result<Vec<Self>, ConfigError> {
        assignments.iter().map(|a| Self::parse(a)).collect()
    }

    /// Applies the assignment to a scenario table.
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), ConfigError> {
        self.key
            .set(table, self.value.clone())
            .map_err(|reason| ConfigError::Override {
                assignment: self.to_string(),
                reason,
            })
    }
}

impl fmt::Display for Override {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

impl core::str::FromStr for Override {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, ConfigError> {
        Self::parse(s)
    }
}

/// A value as given on the command line: TOML, or a string when it is not valid TOML.
pub fn value_of(raw: &str) -> toml::Value {
    let raw = raw.trim();
    match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("just parsed"),
        Err(_) => toml::Value::String(raw.to_string()),
    }
}
