//! Campaign files any reader opens: unique, typed columns in runs.csv and runs.parquet, Parquet
//! metadata, and a summary that reports runs rejected before t = 0 apart (issue #9).

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::record::Field;
use quadctl_report::campaign_outputs::{
    self, DIMENSIONLESS, Kind, Summary, Table, VERSION, kind_of, unit_of,
};
use quadctl_sim::analysis::Metrics;
use quadctl_sim::campaign::{CampaignConfig, Hooks, RunRow, wilson};
use quadctl_sim::presets;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadctl-report-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs 60..100 of `roa-attitude`: tracked runs, runs rejected before t = 0 and runs a guard
/// stopped in flight.
fn roa_slice() -> (CampaignConfig, Vec<RunRow>, Table, Summary) {
    let c = CampaignConfig::from_toml(presets::campaign_text("roa-attitude").unwrap()).unwrap();
    let base = c.base_text(|_| unreachable!("a preset base")).unwrap();
    let stop = AtomicBool::new(false);
    let rows = quadctl_sim::campaign::run(
        &c,
        &base,
        60..100,
        &Hooks {
            stop: &stop,
            progress: &|_, _| {},
        },
    )
    .unwrap();
    let rejected = rows.iter().filter(|r| r.metrics.is_none()).count();
    let stopped_in_flight = rows
        .iter()
        .filter(|r| r.metrics.as_ref().is_some_and(|m| !m.completed))
        .count();
    assert!(
        rejected > 0 && stopped_in_flight > 0 && rows.iter().any(|r| r.outcome.name() == "tracked"),
        "the slice no longer has all three kinds of runs ({rejected} rejected, {stopped_in_flight} stopped): pick another"
    );
    let t = Table::from_rows(&rows);
    let s = campaign_outputs::summarise(&t, &c, 40, false, 1.0);
    (c, rows, t, s)
}

#[test]
fn parquet_has_unique_typed_columns_and_metadata() {
    let (c, rows, t, s) = roa_slice();
    let d = tmp("parquet");
    campaign_outputs::write(&d, &t, &s).unwrap();

    let file = std::fs::File::open(d.join("runs.parquet")).unwrap();
    let reader = SerializedFileReader::new(file).unwrap();
    let meta = reader.metadata().clone();
    let schema = meta.file_metadata().schema_descr_ptr();
    let names: Vec<&str> = schema.columns().iter().map(|c| c.name()).collect();
    let unique: BTreeSet<&str> = names.iter().copied().collect();
    assert_eq!(unique.len(), names.len(), "duplicate columns in {names:?}");
    let ty = |n: &str| {
        let c = schema.columns().iter().find(|c| c.name() == n);
        arrow_type(c.unwrap_or_else(|| panic!("no column {n}")))
    };
    for (n, want) in [
        ("run", "UInt64"),
        ("outcome", "Utf8"),
        ("failure", "Utf8"),
        ("failure_guard", "Utf8"),
        ("completed", "Boolean"),
        ("started", "Boolean"),
        ("steps", "UInt64"),
        ("ev_norm_rms_window", "Float64"),
        ("param.attitude_angle_deg", "Float64"),
    ] {
        assert_eq!(ty(n), want, "column {n}");
    }
    for c in schema.columns() {
        let want = match kind_of(c.name()) {
            Kind::UInt => "UInt64",
            Kind::Float => "Float64",
            Kind::Bool => "Boolean",
            Kind::Text => "Utf8",
        };
        assert_eq!(arrow_type(c), want, "column {}", c.name());
    }
    // The CSV has the same columns in the same order.
    let csv = std::fs::read_to_string(d.join("runs.csv")).unwrap();
    assert_eq!(csv.lines().next().unwrap(), names.join(","));

    // Metadata: footer key-value pairs (also in the Arrow schema, `ARROW:schema`: pyarrow reads
    // it back in python/tests/test_parquet_readers.py).
    let kv: std::collections::BTreeMap<String, String> = meta
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .iter()
        .map(|k| (k.key.clone(), k.value.clone().unwrap_or_default()))
        .collect();
    assert_eq!(kv["quadctl.version"], VERSION);
    assert_eq!(kv["quadctl.campaign"], "roa-attitude");
    assert_eq!(kv["quadctl.seed"], c.seed.to_string());
    assert_eq!(kv["quadctl.base"], "xian2015");
    assert!(!kv["ARROW:schema"].is_empty());
    let units: serde_json::Value = serde_json::from_str(&kv["quadctl.units"]).unwrap();
    assert_eq!(units["t_end_s"], "s");
    assert_eq!(units["param.attitude_angle_deg"], "deg");
    assert_eq!(units["rotor_range_n[1]"], "N");
    assert!(units.get("completed").is_none() && units.get("ev_norm_rms_window").is_none());
    let rg = meta.row_group(0);
    assert!(
        (0..rg.num_columns())
            .all(|i| rg.column(i).compression() == parquet::basic::Compression::SNAPPY),
        "every column chunk is snappy-compressed"
    );

    values_are_the_runs(&reader, &names, &rows);
}

/// A column's type as Arrow names it, from its Parquet physical and logical types (those the
/// Arrow writer gives Float64, UInt64, Boolean and Utf8).
fn arrow_type(c: &parquet::schema::types::ColumnDescriptor) -> &'static str {
    use parquet::basic::{LogicalType, Type};
    match (c.physical_type(), c.logical_type_ref()) {
        (Type::DOUBLE, None) => "Float64",
        (Type::INT64, Some(LogicalType::Integer(t))) if t.bit_width == 64 && !t.is_signed => {
            "UInt64"
        }
        (Type::BOOLEAN, None) => "Boolean",
        (Type::BYTE_ARRAY, Some(LogicalType::String)) => "Utf8",
        other => panic!("column {}: unexpected type {other:?}", c.name()),
    }
}

/// The values of `runs.parquet` are those of the runs, typed (nulls where a run has no value).
fn values_are_the_runs(
    reader: &SerializedFileReader<std::fs::File>,
    names: &[&str],
    rows: &[RunRow],
) {
    assert_eq!(reader.num_row_groups(), 1);
    let at = |n: &str| names.iter().position(|&c| c == n).unwrap();
    let (run, failure, guard) = (at("run"), at("failure"), at("failure_guard"));
    let (completed, started, steps) = (at("completed"), at("started"), at("steps"));
    let ev = at("ev_norm_rms_window");
    let read: Vec<Vec<Field>> = reader
        .get_row_iter(None)
        .unwrap()
        .map(|r| {
            r.unwrap()
                .into_columns()
                .into_iter()
                .map(|(_, f)| f)
                .collect()
        })
        .collect();
    assert_eq!(read.len(), rows.len());
    let text = |f: &Field| match f {
        Field::Str(s) => Some(s.clone()),
        Field::Null => None,
        other => panic!("not a string: {other:?}"),
    };
    let flag = |f: &Field| match f {
        Field::Bool(b) => *b,
        other => panic!("not a boolean: {other:?}"),
    };
    for (r, got) in rows.iter().zip(&read) {
        assert_eq!(got[run], Field::ULong(r.index));
        assert_eq!(got[steps], Field::ULong(r.steps));
        assert_eq!(flag(&got[started]), r.metrics.is_some(), "run {}", r.index);
        assert_eq!(text(&got[failure]), r.failure, "run {}", r.index);
        let Field::Double(e) = got[ev] else {
            panic!("ev_norm_rms_window: {:?}", got[ev])
        };
        match &r.metrics {
            Some(m) => {
                assert_eq!(flag(&got[completed]), m.completed);
                assert_eq!(e.to_bits(), m.ev_norm_rms_window.to_bits());
                assert_eq!(text(&got[guard]), m.failure_guard, "run {}", r.index);
            }
            None => {
                assert!(!flag(&got[completed]) && e.is_nan());
                assert_eq!(
                    text(&got[guard]),
                    Some(r.outcome.name().to_string()),
                    "run {}",
                    r.index
                );
            }
        }
    }
    let done: Vec<bool> = read.iter().map(|g| flag(&g[completed])).collect();
    assert!(done.contains(&true) && done.contains(&false));
}

#[test]
fn csv_reads_back_the_same_table() {
    let (_, _, t, s) = roa_slice();
    let (d1, d2) = (tmp("csv1"), tmp("csv2"));
    campaign_outputs::write(&d1, &t, &s).unwrap();
    let back = Table::read_csv(&d1.join("runs.csv")).unwrap();
    assert_eq!(back.names, t.names);
    campaign_outputs::write(&d2, &back, &s).unwrap();
    for f in ["runs.csv", "runs.parquet"] {
        assert_eq!(
            std::fs::read(d1.join(f)).unwrap(),
            std::fs::read(d2.join(f)).unwrap(),
            "{f} changed through runs.csv"
        );
    }
    // `completed` and `started` are true/false, as in compare.csv and sweep.csv.
    let mut r = csv::Reader::from_path(d1.join("runs.csv")).unwrap();
    let h = r.headers().unwrap().clone();
    let idx = |n: &str| h.iter().position(|x| x == n).unwrap();
    let (ci, si) = (idx("completed"), idx("started"));
    for rec in r.records() {
        let rec = rec.unwrap();
        for i in [ci, si] {
            assert!(matches!(&rec[i], "true" | "false"), "{:?}", &rec[i]);
        }
    }
    // A runs.csv with a column twice (older quadctl) is refused with a reason.
    let p = d1.join("dup.csv");
    std::fs::write(&p, "run,outcome,failure,steps,steps\n0,tracked,,1,1\n").unwrap();
    let e = Table::read_csv(&p).unwrap_err().to_string();
    assert!(
        e.contains("`steps` appears twice") && e.contains("cannot read"),
        "{e}"
    );
    std::fs::write(&p, "run,outcome,failure,completed\n0,tracked,,maybe\n").unwrap();
    let e = Table::read_csv(&p).unwrap_err().to_string();
    assert!(e.contains("`maybe`") && e.contains("completed"), "{e}");
}

#[test]
fn rejected_runs_are_counted_apart() {
    let (_, rows, t, s) = roa_slice();
    let rejected = rows.iter().filter(|r| r.metrics.is_none()).count();
    let tracked = rows
        .iter()
        .filter(|r| r.outcome.name() == "tracked")
        .count();
    assert_eq!(s.runs_rejected, rejected);
    assert_eq!(s.runs_started + s.runs_rejected, s.runs_done);
    assert_eq!(s.tracked, tracked);
    // The existing rate is over all runs; the new ones split it.
    assert_eq!(s.success_rate, tracked as f64 / rows.len() as f64);
    assert_eq!(
        s.success_rate_started,
        tracked as f64 / s.runs_started as f64
    );
    assert!(s.success_rate_started > s.success_rate);
    let (_, lo, hi) = wilson(tracked as u64, s.runs_started as u64);
    assert_eq!(s.success_ci95_started, [lo, hi]);
    assert_eq!(s.start_rate, s.runs_started as f64 / rows.len() as f64);
    let (_, lo, hi) = wilson(s.runs_started as u64, rows.len() as u64);
    assert_eq!(s.start_ci95, [lo, hi]);
    for (k, n) in &s.outcomes {
        let a = s.outcomes_started.get(k).copied().unwrap_or(0);
        let b = s.outcomes_rejected.get(k).copied().unwrap_or(0);
        assert_eq!(a + b, *n, "outcome {k}");
    }
    assert_eq!(s.outcomes_rejected.values().sum::<usize>(), rejected);
    assert!(!s.outcomes_rejected.contains_key("tracked"));
    let d = tmp("summary");
    let md = campaign_outputs::write(&d, &t, &s).unwrap();
    assert!(
        md.contains(&format!("- started: {} of {}", s.runs_started, s.runs_done))
            && md.contains(&format!("among the {} runs that flew", s.runs_started)),
        "{md}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    for k in [
        "success_rate",
        "success_ci95",
        "outcomes",
        "runs_started",
        "runs_rejected",
        "start_rate",
        "start_ci95",
        "success_rate_started",
        "success_ci95_started",
        "outcomes_rejected",
    ] {
        assert!(json.get(k).is_some(), "summary.json lacks {k}");
    }
}

#[test]
fn every_metric_column_has_a_type_and_a_unit() {
    // A metric with every option set shows the JSON type of each field.
    let m = Metrics {
        failure: Some("x".into()),
        failure_guard: Some("g".into()),
        t_settle_e0_0p99_s: Some(1.0),
        t_settle_e0_0p999_s: Some(1.0),
        t_settle_ev_inf_1em2_s: Some(1.0),
        t_settle_ev_inf_1em3_s: Some(1.0),
        t_settle_ez_5cm_s: Some(1.0),
        t_settle_ez_1cm_s: Some(1.0),
        first_switch_s: Some(1.0),
        pos_err_rms_window_m: Some(1.0),
        pos_err_max_window_m: Some(1.0),
        pos_err_max_m: Some(1.0),
        t_settle_pos_5cm_s: Some(1.0),
        ..Default::default()
    };
    let v = serde_json::to_value(&m).unwrap();
    for (k, x) in v.as_object().unwrap() {
        let want = match x {
            serde_json::Value::String(_) => Kind::Text,
            serde_json::Value::Bool(_) => Kind::Bool,
            serde_json::Value::Number(n) if n.is_u64() && k == "steps" => Kind::UInt,
            serde_json::Value::Number(_) | serde_json::Value::Array(_) => Kind::Float,
            other => panic!("metric {k} is {other}"),
        };
        assert_eq!(kind_of(k), want, "metric {k}");
        if want == Kind::Float && k != "integrate_seconds" && !DIMENSIONLESS.contains(&k.as_str()) {
            assert!(unit_of(k).is_some(), "metric {k} has no unit");
        }
    }
    for (k, u) in [
        ("param.plant.mass_kg", Some("kg")),
        ("param.plant.inertia_kg_m2[2]", Some("kg·m²")),
        ("param.disturbance.torque_nm[1].amplitude", Some("N·m")),
        ("param.disturbance.force_z_n.amplitude", Some("N")),
        ("param.controller.rate_hz", Some("Hz")),
        ("param.controller.k1", None),
        ("rotor_range_n[0]", Some("N")),
        ("omega_max_abs_deg_s[2]", Some("deg/s")),
        ("completed", None),
    ] {
        assert_eq!(unit_of(k), u, "{k}");
    }
}

/// A write that fails half-way (a full disk) leaves the previous complete file and no partial
/// sibling; a write that succeeds replaces it whole.
#[test]
fn atomic_writes_keep_the_previous_file_on_failure() {
    use std::io::Write;
    let d = std::env::temp_dir().join(format!("quadctl-atomic-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("runs.csv");
    quadctl_report::output::atomic_write_bytes(&p, b"complete\n").unwrap();
    let r = quadctl_report::output::atomic_write(&p, |f| {
        f.write_all(b"half of a")?;
        Err(std::io::Error::other("No space left on device"))
    });
    assert!(r.is_err());
    assert_eq!(std::fs::read(&p).unwrap(), b"complete\n");
    assert!(!quadctl_report::output::partial_path(&p).exists());
    quadctl_report::output::atomic_write_bytes(&p, b"new\n").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"new\n");
}

/// The first `n` runs of `roa-attitude`.
fn roa_rows(n: u64) -> Vec<RunRow> {
    let c = CampaignConfig::from_toml(presets::campaign_text("roa-attitude").unwrap()).unwrap();
    let base = c.base_text(|_| unreachable!()).unwrap();
    let stop = AtomicBool::new(false);
    let hooks = Hooks {
        stop: &stop,
        progress: &|_, _| {},
    };
    quadctl_sim::campaign::run(&c, &base, 0..n, &hooks).unwrap()
}

/// A run log cut anywhere (a SIGKILL while appending) reads back as its complete rows.
#[test]
fn a_cut_run_log_reads_as_its_complete_rows() {
    let rows = roa_rows(6);
    let t = Table::from_rows(&rows);
    let bytes = t.csv_bytes(true);
    let d = std::env::temp_dir().join(format!("quadctl-log-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("runlog.csv");
    let header_len = bytes.iter().position(|b| *b == b'\n').unwrap() + 1;
    let mut last = 0;
    for cut in (header_len..=bytes.len()).step_by(37).chain([bytes.len()]) {
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let (got, valid) = Table::read_log(&p).unwrap();
        assert!(got.len() >= last && valid as usize <= cut);
        assert_eq!(
            got.csv_bytes(true),
            t.head(got.len()).csv_bytes(true),
            "cut at {cut}"
        );
        last = got.len();
    }
    assert_eq!(last, 6);
}

/// A damaged row with complete rows after it is not a cut append: reading the log refuses it,
/// naming the row, instead of dropping it and every row after it (the campaign would then
/// truncate the log there and run those runs again, or lose them).
#[test]
fn a_damaged_row_inside_a_run_log_is_an_error() {
    let rows = roa_rows(4);
    let text = String::from_utf8(Table::from_rows(&rows).csv_bytes(true)).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    // Row 2 (line 3): its run index is no number.
    lines[2] = format!("x{}", lines[2]);
    let d = std::env::temp_dir().join(format!("quadctl-damaged-log-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join("runlog.csv");
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    let err = Table::read_log(&p).unwrap_err().to_string();
    assert!(
        err.contains("row 2: bad run index") && err.contains("rows follow"),
        "unexpected error: {err}"
    );
    // The same damage on the last row is a cut append: the rows before it.
    std::fs::write(&p, lines[..3].join("\n") + "\n").unwrap();
    let (got, _) = Table::read_log(&p).unwrap();
    assert_eq!(got.len(), 1);
}
