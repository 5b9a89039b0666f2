//! Typed access to the fields of [`Metrics`] by their `summary.json` names, for the tables of
//! `sweep`, `compare` and campaigns: no round trip through JSON, and a name that is not a metric
//! is an error listing the ones that are.

use crate::analysis::Metrics;

/// One metric's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MetricValue<'a> {
    /// A flag (`completed`).
    Bool(bool),
    /// A count (`steps`).
    Count(u64),
    /// A number (NaN when not computed).
    Num(f64),
    /// A time that may never have happened (a settling time), or a value not computed.
    Maybe(Option<f64>),
    /// Per axis or `[low, high]`.
    Array(&'a [f64]),
    /// Text that may be absent (`failure`).
    Text(Option<&'a str>),
}

impl MetricValue<'_> {
    /// The value as one number: booleans 0/1, a missing value NaN, an array its largest element;
    /// `None` for text.
    pub fn scalar(&self) -> Option<f64> {
        match *self {
            MetricValue::Bool(b) => Some(f64::from(u8::from(b))),
            MetricValue::Count(c) => Some(c as f64),
            MetricValue::Num(x) => Some(x),
            MetricValue::Maybe(x) => Some(x.unwrap_or(f64::NAN)),
            MetricValue::Array(a) => Some(a.iter().copied().fold(f64::NAN, f64::max)),
            MetricValue::Text(_) => None,
        }
    }
}

/// A number as `summary.json` has it: a non-finite value is written as null, read back as NaN.
#[inline]
pub fn as_summary(x: f64) -> f64 {
    if x.is_finite() { x } else { f64::NAN }
}

/// How many metrics [`Metrics::fields`] lists.
pub const METRIC_COUNT: usize = 51;

/// One row of the metric table: a `summary.json` name, how it reads ([`MetricValue`]'s variant)
/// and its unit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MetricInfo {
    /// The field's name in `summary.json`.
    pub name: &'static str,
    /// How the value reads.
    pub kind: MetricKind,
    /// SI (angles in deg where the name says so); `None` for dimensionless values, counts, flags
    /// and text.
    pub unit: Option<&'static str>,
}

/// The variant of [`MetricValue`] a metric reads as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MetricKind {
    /// [`MetricValue::Bool`].
    Bool,
    /// [`MetricValue::Count`].
    Count,
    /// [`MetricValue::Num`].
    Num,
    /// [`MetricValue::Maybe`].
    Maybe,
    /// [`MetricValue::Array`].
    Array,
    /// [`MetricValue::Text`].
    Text,
}

/// The one table of the metrics: `name: Kind[, "unit"];` gives [`METRICS`] and
/// [`Metrics::fields`].
macro_rules! metric_table {
    ($($name:ident: $kind:ident $(, $unit:literal)?;)*) => {
        /// Every metric, in `summary.json` order, with its kind and unit.
        pub static METRICS: [MetricInfo; METRIC_COUNT] = [$(MetricInfo {
            name: stringify!($name),
            kind: MetricKind::$kind,
            unit: metric_table!(@unit $($unit)?),
        }),*];

        impl Metrics {
            /// Every metric with its `summary.json` name, in that file's order (`not_computed`, a
            /// map of reasons, is not a metric).
            pub fn fields(&self) -> [(&'static str, MetricValue<'_>); METRIC_COUNT] {
                [$((stringify!($name), metric_table!(@value $kind self.$name))),*]
            }
        }
    };
    (@unit) => { None };
    (@unit $unit:literal) => { Some($unit) };
    (@value Bool $e:expr) => { MetricValue::Bool($e) };
    (@value Count $e:expr) => { MetricValue::Count($e) };
    (@value Num $e:expr) => { MetricValue::Num($e) };
    (@value Maybe $e:expr) => { MetricValue::Maybe($e) };
    (@value Array $e:expr) => { MetricValue::Array(&$e) };
    (@value Text $e:expr) => { MetricValue::Text($e.as_deref()) };
}

metric_table! {
    completed: Bool;
    t_end_s: Num, "s";
    failure: Text;
    failure_guard: Text;
    steps: Count;
    integrate_seconds: Num, "s";
    t_settle_e0_0p99_s: Maybe, "s";
    t_settle_e0_0p999_s: Maybe, "s";
    t_settle_ev_inf_1em2_s: Maybe, "s";
    t_settle_ev_inf_1em3_s: Maybe, "s";
    t_settle_ez_5cm_s: Maybe, "s";
    t_settle_ez_1cm_s: Maybe, "s";
    window_s: Array, "s";
    ev_norm_rms_window: Num;
    ev_norm_max_window: Num;
    ez_rms_window_m: Num, "m";
    ez_max_abs_window_m: Num, "m";
    ez_mean_window_m: Num, "m";
    omega_max_abs_deg_s: Array, "deg/s";
    omega_max_abs_after_deg_s: Array, "deg/s";
    omega_after_s: Num, "s";
    settle_after_s: Num, "s";
    tau_max_abs_settled_nm: Array, "N·m";
    tau_lp_max_abs_settled_nm: Array, "N·m";
    u_range_settled_n: Array, "N";
    u_lp_range_settled_n: Array, "N";
    rotor_range_n: Array, "N";
    rotor_lp_range_n: Array, "N";
    rotor_range_settled_n: Array, "N";
    rotor_lp_range_settled_n: Array, "N";
    rotor_lp_peak_t_s: Num, "s";
    time_negative_thrust_s: Num, "s";
    time_below_ground_s: Num, "s";
    time_saturated_s: Num, "s";
    nhat_max_abs: Array, "N·m";
    nhat_max_abs_window: Array, "N·m";
    nhat_max_abs_before_window: Array, "N·m";
    first_switch_s: Maybe, "s";
    lp_valid_s: Array, "s";
    tv_tau_per_s_window: Array, "N·m/s";
    tv_u_per_s_window: Num, "N/s";
    switch_rate_hz_window: Array, "Hz";
    tau_hf_power_window_nm2: Array, "(N·m)²";
    u_hf_power_window_n2: Num, "N²";
    xy_drift_max_m: Num, "m";
    tau_energy_nm2_s: Num, "(N·m)²·s";
    u_energy_n2_s: Num, "N²·s";
    pos_err_rms_window_m: Maybe, "m";
    pos_err_max_window_m: Maybe, "m";
    pos_err_max_m: Maybe, "m";
    t_settle_pos_5cm_s: Maybe, "s";
}

/// The row of metric `name` (a `summary.json` key; `name[i]` is read as `name`).
pub fn info(name: &str) -> Option<&'static MetricInfo> {
    let base = name.split('[').next().unwrap_or(name);
    METRICS.iter().find(|m| m.name == base)
}

impl Metrics {
    /// The metric called `name`.
    pub fn field(&self, name: &str) -> Option<MetricValue<'_>> {
        self.fields()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, v)| v)
    }

    /// A metric as a number: `name` a metric, or `name[i]` one element of an array metric; a bare
    /// array gives its largest element, a settling time that never happened NaN, and a
    /// non-finite value NaN ([`as_summary`]).
    pub fn value(&self, name: &str) -> Result<f64, String> {
        let (key, idx) = match name.split_once('[') {
            Some((k, rest)) => (
                k,
                Some(
                    rest.strip_suffix(']')
                        .and_then(|i| i.parse::<usize>().ok())
                        .ok_or_else(|| format!("bad index in `{name}`"))?,
                ),
            ),
            None => (name, None),
        };
        let field = self.field(key).ok_or_else(|| {
            // The numeric ones: a text (`failure`) is refused below.
            let keys: Vec<&str> = self
                .fields()
                .iter()
                .filter(|(_, v)| v.scalar().is_some())
                .map(|(n, _)| *n)
                .collect();
            format!("unknown metric `{key}` (one of: {})", keys.join(", "))
        })?;
        match (field, idx) {
            (MetricValue::Array(a), Some(i)) => a
                .get(i)
                .copied()
                .map(as_summary)
                .ok_or_else(|| format!("`{name}`: index out of range (length {})", a.len())),
            (_, Some(_)) => Err(format!("metric `{key}` is not an array")),
            (v, None) => v.scalar().map(as_summary).ok_or_else(|| {
                format!("metric `{name}` is text, not a number (summary.json holds it)")
            }),
        }
    }
}
