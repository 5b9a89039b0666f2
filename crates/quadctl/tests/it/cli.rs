//! CLI behaviour: outputs of a good run, and a clear error with a non-zero exit for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn quadctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .output()
        .expect("quadctl runs")
}

/// Runs and expects success (stderr in the message otherwise).
fn succeeds(args: &[&str]) -> Output {
    let o = quadctl(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadctl-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs, expects exit code 1, no panic, and a message containing every `needle`.
fn rejects(args: &[&str], needles: &[&str]) {
    let o = quadctl(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(1),
        "{args:?}: exit {:?}, stderr: {err}",
        o.status.code()
    );
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
}

/// `quadctl run xian2015 --out OUT --set SET`: rejected with every needle.
fn rejects_set(out: &str, set: &str, needles: &[&str]) {
    rejects(&["run", "xian2015", "--out", out, "--set", set], needles);
}

fn preset_with(edit: impl Fn(String) -> String, dir: &Path) -> String {
    let o = quadctl(&["show", "xian2015"]);
    assert!(o.status.success());
    let p = dir.join("s.toml");
    std::fs::write(&p, edit(String::from_utf8(o.stdout).unwrap())).unwrap();
    p.to_string_lossy().into_owned()
}

#[test]
fn bad_inputs_are_clear_errors() {
    let d = tmp("bad");
    let out = d.join("out");
    let out = path(&out);
    rejects(
        &["run", "/nonexistent/scenario.toml", "--out", out],
        &["cannot read scenario file", "/nonexistent/scenario.toml"],
    );
    rejects(
        &["run", "no-such-preset", "--out", out],
        &["neither a scenario preset", "xian2015"],
    );
    let f = preset_with(|s| s.replace("[plant]", "[plant\n"), &d);
    rejects(&["run", &f, "--out", out], &["cannot parse scenario"]);
    let f = preset_with(
        |s| s.replace("mass_kg = 2.0", "mass_kg = 2.0\nmass_lb = 4.4"),
        &d,
    );
    rejects(&["run", &f, "--out", out], &["unknown field", "mass_lb"]);
    let f = preset_with(|s| s.replace("mass_kg = 2.0", "mass_kg = -2.0"), &d);
    rejects(
        &["run", &f, "--out", out],
        &["plant.mass_kg", "-2.0", "positive"],
    );
    rejects_set(out, "sim.step_s=0", &["sim.step_s"]);
    rejects_set(out, "sim.step_s=-1e-4", &["sim.step_s"]);
    rejects_set(out, "sim.t_final_s=0", &["sim.t_final_s"]);
    rejects_set(out, "sim.t_final_s=-5", &["sim.t_final_s"]);
    rejects_set(out, "plant.mass_kg=nan", &["plant.mass_kg", "NaN"]);
    rejects_set(out, "controller.k2=nan", &["controller.k2"]);
    rejects_set(out, "initial.q=[0,0,0,0]", &["initial.q", "zero norm"]);
    rejects_set(out, "initial.q=[0,0,1,0]", &["initial.q", "e0(0)", "180°"]);
    rejects_set(out, "controller.k2=\"x\"", &["controller.k2"]);
    rejects_set(out, "oops", &["--set", "key=value"]);
    rejects(&["show", "nope"], &["unknown preset"]);
    assert!(
        !Path::new(out).exists(),
        "a rejected run must not create outputs"
    );
}

#[test]
fn run_writes_the_contracted_outputs() {
    let d = tmp("run");
    let out = d.join("out");
    succeeds(&[
        "run",
        "xian2015",
        "--out",
        path(&out),
        "--set",
        "sim.t_final_s=1",
    ]);
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let mut required: Vec<String> = "t q0 q1 q2 q3 qd0 qd1 qd2 qd3 e0 ev1 ev2 ev3 w1 w2 w3 z z_d e_z tau1 tau2 tau3 u f1 f2 f3 f4 nhat1 nhat2 nhat3 tau1_lp tau2_lp tau3_lp u_lp f1_lp f2_lp f3_lp f4_lp"
        .split(' ')
        .map(String::from)
        .collect();
    required.sort();
    for c in &required {
        assert!(header.contains(&c.as_str()), "column {c} missing");
    }
    assert_eq!(csv.lines().count(), 1 + 1001, "1 kHz over 0–1 s, both ends");
    let summary: String = std::fs::read_to_string(out.join("summary.json")).unwrap();
    for k in [
        "\"steps\"",
        "\"integrate_seconds\"",
        "\"t_settle_e0_0p99_s\"",
        "\"switch_rate_hz_window\"",
        "\"tv_tau_per_s_window\"",
    ] {
        assert!(summary.contains(k), "{k} missing from summary.json");
    }
    let resolved = std::fs::read_to_string(out.join("resolved.toml")).unwrap();
    assert!(
        resolved.contains("seed = 0")
            && resolved.contains("quadctl 0.")
            && resolved.contains("t_final_s = 1.0")
    );
    for f in [
        "fig2_attitude_error",
        "fig3_altitude",
        "fig4_attitude",
        "fig5_angular_velocity",
        "fig6_controls",
        "fig7_rotor_thrusts",
        "fig8_nn_output",
    ] {
        for ext in ["png", "svg"] {
            let p = out.join("figures").join(format!("{f}.{ext}"));
            assert!(
                std::fs::metadata(&p)
                    .map(|m| m.len() > 1000)
                    .unwrap_or(false),
                "{} missing",
                p.display()
            );
        }
    }
    // The resolved config runs again and gives the same series.
    let out2 = d.join("again");
    succeeds(&[
        "run",
        path(&out.join("resolved.toml")),
        "--out",
        path(&out2),
        "--no-figures",
    ]);
    assert_eq!(
        std::fs::read_to_string(out2.join("timeseries.csv")).unwrap(),
        csv
    );
    assert!(!out2.join("figures").exists());
}

#[test]
fn a_run_stopped_by_a_guard_keeps_its_data() {
    let d = tmp("guard");
    let out = d.join("out");
    // The literal preset's initial torque kick on a vehicle with 1/60 of the inertia spins it up
    // so fast that one RK4 step of 0.1 ms no longer keeps ‖q‖ = 1.
    let o = quadctl(&[
        "run",
        "xian2015-literal",
        "--out",
        path(&out),
        "--no-figures",
        "--set",
        "plant.inertia_kg_m2=[0.02,0.02,0.04]",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("at t = ") && err.contains("norm of q drifted"),
        "{err}"
    );
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert!(csv.lines().count() > 2, "data up to the failure is written");
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(
        summary.contains("\"completed\": false") && summary.contains("norm_drift"),
        "{summary}"
    );
}

#[test]
fn presets_and_show() {
    let o = quadctl(&["presets"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for p in [
        "xian2015",
        "xian2015-literal",
        "xian2015-corrected",
        "xian2015-realistic",
        "robustness-paper",
        "roa-attitude",
    ] {
        assert!(s.contains(p), "{p} not listed");
    }
    let o = quadctl(&["show", "roa-attitude"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("angle-sweep"));
    let o = quadctl(&["show", "xian2015-literal"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("k1z_n = 3.0"));
    // Vehicles (issue #10): listed; `show vehicle:NAME` prints the file and what it derives;
    // a bare `xian2015` is still the scenario.
    for v in ["crazyflie2", "hummingbird"] {
        assert!(s.contains(v), "{v} not listed");
    }
    let o = quadctl(&["show", "vehicle:crazyflie2"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && t.contains("[vehicle]") && t.contains("Förster"),
        "{t}"
    );
    assert!(t.contains("thrust/weight 2.41"), "{t}");
    let o = quadctl(&["show", "xian2015"]);
    assert!(String::from_utf8_lossy(&o.stdout).contains("[controller]"));
    rejects(&["show", "vehicle:nope"], &["vehicle", "crazyflie2"]);
}

/// `--vehicle`: the paper's scenario on the Crazyflie flies (similarity rule); an unknown
/// vehicle is refused naming the built-ins; the resolved scenario names the vehicle and runs.
#[test]
fn run_on_another_vehicle() {
    let d = tmp("vehicle");
    let out = d.join("cf");
    let o = quadctl(&[
        "run",
        "xian2015",
        "--vehicle",
        "crazyflie2",
        "--set",
        "sim.t_final_s=3",
        "--set",
        "metrics.steady_window_s=[2.0,3.0]",
        "--set",
        "metrics.settle_after_s=2.0",
        "--out",
        out.to_str().unwrap(),
        "--no-figures",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resolved = std::fs::read_to_string(out.join("resolved.toml")).unwrap();
    assert!(
        resolved.contains("vehicle = \"crazyflie2\"") && resolved.contains("mass_kg = 0.027"),
        "{resolved}"
    );
    assert!(resolved.contains("torque_scale"), "{resolved}");
    let again = d.join("again");
    let o = quadctl(&[
        "run",
        out.join("resolved.toml").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
        "--no-figures",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(out.join("timeseries.csv")).unwrap(),
        std::fs::read(again.join("timeseries.csv")).unwrap(),
        "the resolved scenario flies the same run"
    );
    rejects(
        &[
            "run",
            "xian2015",
            "--vehicle",
            "nope",
            "--out",
            d.join("x").to_str().unwrap(),
        ],
        &[
            "--vehicle: `nope` is neither a vehicle preset",
            "crazyflie2",
        ],
    );
    // A near miss: the message Python gives too (one front end), with the nearest name.
    rejects(
        &[
            "run",
            "xian2015",
            "--vehicle",
            "crazyflie",
            "--out",
            d.join("x").to_str().unwrap(),
        ],
        &["did you mean `crazyflie2`?"],
    );
    // `--vehicle-scaling` without `--vehicle` is a usage error (exit 1, as every bad input).
    rejects(
        &["check", "xian2015", "--vehicle-scaling", "none"],
        &["required", "--vehicle <NAME|FILE>"],
    );
}

#[test]
fn reproduce_writes_the_report() {
    let d = tmp("repro");
    let o = quadctl(&[
        "reproduce",
        "--out",
        path(&d),
        "--set",
        "sim.t_final_s=2",
        "--set",
        "metrics.steady_window_s=[1.0,2.0]",
        "--set",
        "metrics.settle_after_s=1.0",
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(stdout.contains("e_z → 0 in < 1 s"));
    // The claims table fits 100 columns (cells wrap: report::wrap's test shows nothing is cut),
    // and a one-line count ends.
    for l in stdout.lines().filter(|l| l.contains(" | ")) {
        // Columns on a terminal: combining marks (the `n̂` of a claim) take none.
        let cols = l
            .chars()
            .filter(|c| !matches!(*c as u32, 0x300..=0x36F))
            .count();
        assert!(cols <= 100, "{cols} columns: {l}");
    }
    assert!(
        stdout.contains("claims that hold: xian2015-literal ")
            && stdout.contains(", xian2015 ")
            && stdout.contains("report.html for why"),
        "{stdout}"
    );
    // The report says what its --set changed (it described the presets as shipped, alone).
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(
        md.contains("**Flown with overrides** (`--set`, applied to every preset and the realism study): `sim.t_final_s=2`, `metrics.steady_window_s=[1.0,2.0]`, `metrics.settle_after_s=1.0`."),
        "{}",
        &md[..md.len().min(2000)]
    );
    assert!(
        std::fs::read_to_string(d.join("report.html"))
            .unwrap()
            .contains("Flown with overrides")
    );
    // --json: the claims as JSON, nothing else on stdout.
    let j = quadctl(&[
        "reproduce",
        "-o",
        path(&d.join("j")),
        "--no-figures",
        "--json",
        "-q",
        "--set",
        "sim.t_final_s=1",
        "--set",
        "metrics.steady_window_s=[0.5,1.0]",
        "--set",
        "metrics.settle_after_s=0.5",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).expect("reproduce --json");
    let presets = v["presets"].as_array().unwrap();
    assert_eq!(presets.len(), 3);
    let n = presets[0]["verdicts"].as_array().unwrap().len();
    assert_eq!(presets[0]["claims"], n);
    let held = presets[0]["verdicts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["holds"] == true)
        .count();
    assert_eq!(presets[0]["claims_hold"], held);
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(
        md.contains("| e0 → 1 in < 1 s")
            && md.contains("`xian2015-literal`")
            && md.contains("**fails**")
    );
    let html = std::fs::read_to_string(d.join("report.html")).unwrap();
    assert!(
        html.contains("<svg") && html.contains("<table>"),
        "self-contained HTML with inline figures"
    );
    for p in ["xian2015", "xian2015-literal", "xian2015-corrected"] {
        assert!(d.join(p).join("summary.json").exists());
    }
}

#[test]
fn sweep_tabulates_and_plots_a_parameter() {
    let d = tmp("sweep");
    let out = d.join("out");
    succeeds(&[
        "sweep",
        "xian2015-realistic",
        "--param",
        "controller.rate_hz=100,500",
        "--set",
        "sim.t_final_s=1",
        "--metrics",
        "ev_norm_rms_window,time_saturated_s,rotor_range_n[1]",
        "--out",
        path(&out),
    ]);
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "controller.rate_hz,completed,failure,ev_norm_rms_window,time_saturated_s,rotor_range_n[1]"
    );
    assert_eq!(csv.lines().count(), 3);
    for f in ["sweep.md", "sweep.json", "sweep.png", "sweep.svg"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let e = d.join("e");
    let e = path(&e);
    rejects(
        &[
            "sweep",
            "xian2015-realistic",
            "--param",
            "controller.rate_hz=100,300",
            "--out",
            e,
        ],
        &["sim.step_s"],
    );
    rejects(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.rate_hz",
            "--out",
            e,
        ],
        &["key=v1,v2"],
    );
    rejects(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.k2=1,2",
            "--metrics",
            "no_such_metric",
            "--out",
            e,
        ],
        &["unknown metric", "no_such_metric"],
    );
    rejects(
        &[
            "sweep",
            "xian2015",
            "--param",
            "plant.mass_kg=2,-1",
            "--out",
            e,
        ],
        &["plant.mass_kg"],
    );
    assert!(!Path::new(e).exists(), "a rejected sweep writes nothing");
}

#[test]
fn compare_output_is_stable_in_shape() {
    let d = tmp("compare");
    let out = d.join("out");
    succeeds(&[
        "compare",
        "xian2015",
        "--controllers",
        "xian2015-ofb,pd-fullstate,rise-fullstate",
        "--suite",
        "standard",
        "--set",
        "sim.t_final_s=2",
        "--set",
        "metrics.steady_window_s=[1.0,2.0]",
        "--out",
        path(&out),
    ]);
    let csv = std::fs::read_to_string(out.join("compare.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("scenario,controller,measures,completed,failure,t_settle_e0_0p99_s,"),
        "{header}"
    );
    for col in [
        "ev_norm_rms_window",
        "tau_energy_nm2_s",
        "u_energy_n2_s",
        "rotor_range_n[1]",
        "time_saturated_s",
        "switch_rate_hz_window",
    ] {
        assert!(header.split(',').any(|c| c == col), "column {col} missing");
    }
    // 5 scenarios × 3 controllers, in a stable order.
    let rows: Vec<(String, String)> = csv
        .lines()
        .skip(1)
        .map(|l| {
            let mut f = l.split(',');
            (f.next().unwrap().to_string(), f.next().unwrap().to_string())
        })
        .collect();
    assert_eq!(rows.len(), 15);
    assert_eq!(rows[0], ("paper".to_string(), "xian2015-ofb".to_string()));
    assert_eq!(
        rows[14],
        ("mass-inertia-30%".to_string(), "rise-fullstate".to_string())
    );
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        md.contains("q, z (output)") && md.contains("q, ω, z, ż (full state)"),
        "what each controller measured"
    );
    assert!(md.contains("## Summary"));
    let html = std::fs::read_to_string(out.join("compare.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("<table>"));
    assert!(
        out.join("paper")
            .join("pd-fullstate")
            .join("summary.json")
            .exists()
    );
    // Directory names are shell- and URL-safe (the scenario column keeps the case's name).
    let mut dirs = Vec::new();
    for e in std::fs::read_dir(&out).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_dir() {
            dirs.push(e.file_name().to_string_lossy().into_owned());
        }
    }
    dirs.sort();
    assert_eq!(
        dirs,
        [
            "attitude-150deg",
            "disturbance-2x",
            "mass-inertia-30pct",
            "mass-inertia-plus30pct",
            "paper"
        ]
    );
    assert!(
        out.join("mass-inertia-plus30pct/rise-fullstate/summary.json")
            .exists()
    );
    assert!(
        md.contains("](mass-inertia-plus30pct/figures/"),
        "figure links"
    );
    let e = d.join("e");
    rejects(
        &[
            "compare",
            "xian2015",
            "--controllers",
            "lqr",
            "--out",
            path(&e),
        ],
        &["unknown controller", "lqr"],
    );
}

#[test]
fn check_prints_each_condition() {
    // A violated condition exits 3 (documented), like `cargo fmt --check`; all holding exits 0.
    let o = quadctl(&["check", "xian2015-literal"]);
    assert_eq!(o.status.code(), Some(3), "{o:?}");
    assert!(String::from_utf8_lossy(&o.stderr).contains("(82) k1z"));
    let ok = quadctl(&["check", "xian2015"]);
    assert_eq!(ok.status.code(), Some(0), "{ok:?}");
    let oks = String::from_utf8_lossy(&ok.stdout);
    assert!(!oks.contains("worst case") && oks.contains("R17"), "{oks}");
    let s = String::from_utf8_lossy(&o.stdout);
    let line = s
        .lines()
        .find(|l| l.starts_with("(82) k1z"))
        .expect("(82) row");
    assert!(
        line.contains("27.8") && line.contains("VIOLATED") && line.contains("28.2"),
        "{line}"
    );
    rejects(&["check", "nope"], &["neither a scenario preset"]);
}

/// `quadctl campaign robustness-paper --runs 12 --out D/NAME EXTRA…`; returns D/NAME.
fn campaign12(d: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = d.join(name);
    let mut args = vec![
        "campaign",
        "robustness-paper",
        "--runs",
        "12",
        "--out",
        path(&out),
    ];
    args.extend_from_slice(extra);
    succeeds(&args);
    out
}

fn bytes(p: &Path, f: &str) -> Vec<u8> {
    std::fs::read(p.join(f)).unwrap()
}

#[test]
fn campaign_is_identical_for_any_thread_count_and_sharding() {
    let d = tmp("campaign");
    let run = |name: &str, extra: &[&str]| campaign12(&d, name, extra);
    let one = run("t1", &["--threads", "1"]);
    let two = run("t2", &["--threads", "2"]);
    assert_eq!(
        bytes(&one, "runs.csv"),
        bytes(&two, "runs.csv"),
        "1 and 2 threads differ"
    );
    assert_eq!(bytes(&one, "runs.parquet"), bytes(&two, "runs.parquet"));
    // The lock-step engine (default) and the scalar runner give the same bytes.
    let scalar = run("scalar", &["--engine", "scalar"]);
    assert_eq!(
        bytes(&one, "runs.csv"),
        bytes(&scalar, "runs.csv"),
        "batch and scalar engines differ"
    );
    let summary = String::from_utf8(bytes(&scalar, "summary.json")).unwrap();
    assert!(summary.contains("\"engine\": \"scalar\""), "{summary}");
    rejects(
        &[
            "campaign",
            "robustness-paper",
            "--engine",
            "gpu",
            "--out",
            "x",
        ],
        &["gpu"],
    );
    let s1 = run("s1", &["--shard", "1/3"]);
    let s2 = run("s2", &["--shard", "2/3"]);
    let s3 = run("s3", &["--shard", "3/3"]);
    let merged = d.join("merged");
    succeeds(&[
        "campaign",
        "merge",
        path(&s3),
        path(&s1),
        path(&s2),
        "--out",
        path(&merged),
    ]);
    assert_eq!(
        bytes(&one, "runs.csv"),
        bytes(&merged, "runs.csv"),
        "shards merged differ from one run"
    );
    assert_eq!(
        bytes(&one, "runs.parquet"),
        bytes(&merged, "runs.parquet"),
        "merged runs.parquet differs"
    );
    // The same merge again replaces its own output without --force (it was refused).
    succeeds(&[
        "campaign",
        "merge",
        path(&s3),
        path(&s1),
        path(&s2),
        "--out",
        path(&merged),
    ]);
    assert_eq!(bytes(&one, "runs.csv"), bytes(&merged, "runs.csv"));
    // The merged directory replays any run (merge carries campaign.toml and base.toml).
    assert_eq!(bytes(&one, "base.toml"), bytes(&merged, "base.toml"));
    // A run that started (a run rejected before t = 0 writes no summary to compare).
    let started = runs_csv(&merged)
        .into_iter()
        .find(|r| r["outcome"] != "tilt_singular")
        .expect("a run that started")["run"]
        .parse()
        .unwrap();
    replay_matches(&merged, started, &d.join("replay-7"), false);
    let csv = String::from_utf8(bytes(&one, "runs.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    assert!(
        header.starts_with("run,outcome,failure,param.plant.mass_kg,param.plant.inertia_kg_m2[0]"),
        "{header}"
    );
    assert!(header.contains("param.attitude_angle_deg") && header.contains("ev_norm_rms_window"));
    assert_eq!(csv.lines().count(), 13);
    for f in [
        "summary.json",
        "campaign.md",
        "campaign.html",
        "figures/success_vs_attitude_angle.png",
        "figures/hist_ev_norm_rms_window.svg",
    ] {
        assert!(one.join(f).exists(), "{f} missing");
    }
    let summary: String = String::from_utf8(bytes(&one, "summary.json")).unwrap();
    assert!(summary.contains("\"success_ci95\"") && summary.contains("\"drone_steps_per_second\""));
    merges_are_refused(&d, &s1, &s2);
}

/// Merging a shard twice, shards of two campaigns, or of two resolved bases is refused.
fn merges_are_refused(d: &Path, s1: &Path, s2: &Path) {
    let e = d.join("e");
    // Named as the slip it is (it said only "run 0 appears in two shards").
    rejects(
        &["campaign", "merge", path(s1), path(s1), "--out", path(&e)],
        &["is given twice (as `", "list each shard once"],
    );
    let other = d.join("other");
    let o = quadctl(&[
        "campaign",
        "roa-attitude",
        "--runs",
        "2",
        "--out",
        path(&other),
    ]);
    assert!(o.status.success());
    rejects(
        &[
            "campaign",
            "merge",
            path(s1),
            path(&other),
            "--out",
            path(&e),
        ],
        &["another campaign"],
    );
    // Same campaign file, another resolved base: refused too (replay would draw other runs).
    let edited = d.join("edited");
    std::fs::create_dir_all(&edited).unwrap();
    for f in ["campaign.toml", "runs.csv", "summary.json"] {
        std::fs::copy(s2.join(f), edited.join(f)).unwrap();
    }
    let base = String::from_utf8(bytes(s2, "base.toml")).unwrap();
    std::fs::write(
        edited.join("base.toml"),
        base.replace("seed = 0", "seed = 1"),
    )
    .unwrap();
    assert_ne!(bytes(&edited, "base.toml"), bytes(s2, "base.toml"));
    rejects(
        &[
            "campaign",
            "merge",
            path(s1),
            path(&edited),
            "--out",
            path(&e),
        ],
        &["another base scenario", "base.toml"],
    );
}

#[test]
fn bad_campaigns_are_clear_errors() {
    let d = tmp("badcampaign");
    let out = d.join("out");
    let out = path(&out);
    let write = |body: &str| {
        let p = d.join("c.toml");
        std::fs::write(&p, body).unwrap();
        p.to_string_lossy().into_owned()
    };
    let head = "name = \"x\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\n";
    rejects(
        &[
            "campaign",
            &write(&format!(
                "{head}[[param]]\nkey = \"plant.mass_kg\"\ndist = {{ kind = \"uniform\", low = 2, high = 1 }}\n"
            )),
            "--out",
            out,
        ],
        &["param[0].dist.high"],
    );
    rejects(
        &[
            "campaign",
            &write(&format!(
                "{head}[[param]]\nkey = \"plant.no_such\"\ndist = {{ kind = \"uniform\", low = 1, high = 2 }}\nrelative = true\n"
            )),
            "--out",
            out,
        ],
        &["plant.no_such"],
    );
    rejects(
        &[
            "campaign",
            &write(&format!("{head}runz = 3\n")),
            "--out",
            out,
        ],
        &["unknown field", "runz"],
    );
    rejects(
        &[
            "campaign",
            &write("name = \"x\"\nseed = 1\nruns = 0\nbase = \"xian2015\"\n"),
            "--out",
            out,
        ],
        &["runs"],
    );
    rejects(
        &[
            "campaign",
            "robustness-paper",
            "--shard",
            "3/2",
            "--out",
            out,
        ],
        &["--shard"],
    );
    rejects(
        &["campaign", "/no/such/campaign.toml", "--out", out],
        &["cannot read campaign file"],
    );
    // The front end's message, as Python's: a misspelt preset gets a did-you-mean.
    rejects(
        &["campaign", "robustnes-paper", "--out", out],
        &[
            "neither a campaign preset",
            "did you mean `robustness-paper`?",
        ],
    );
    rejects(
        &[
            "campaign",
            &write("name = \"x\"\nseed = 1\nruns = 2\nbase = \"missing.toml\"\n"),
            "--out",
            out,
        ],
        &["cannot read base scenario"],
    );
    // A base file is bounded as every input is (`/dev/zero` filled memory).
    rejects(
        &[
            "campaign",
            &write("name = \"x\"\nseed = 1\nruns = 2\nbase = \"/dev/zero\"\n"),
            "--out",
            out,
        ],
        &["cannot read base scenario", "at most 4.0 MB"],
    );
    // A campaign as the base (a preset's name, or a file) is named as such (they said "no such
    // file" and "the scenario has no `plant`").
    let camp = d.join("camp.toml");
    std::fs::write(
        &camp,
        quadctl_sim::presets::campaign_text("robustness-paper").unwrap(),
    )
    .unwrap();
    for base in ["robustness-figure8", path(&camp)] {
        let text = format!("name = \"x\"\nseed = 1\nruns = 2\nbase = {base:?}\n");
        rejects(
            &["campaign", &write(&text), "--out", out],
            &["`base`", "not a scenario", "xian2015"],
        );
    }
}

/// `quadctl campaign ARGS…` spawned, its stderr piped.
fn spawn_campaign(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .arg("campaign")
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits (up to 120 s) until the run log in `dir` holds at least `rows` complete rows.
fn wait_for_log_rows(dir: &Path, rows: usize) {
    let t0 = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(dir.join("runlog.csv"))
            .map(|t| t.matches('\n').count().saturating_sub(1))
            .unwrap_or(0);
        if n >= rows {
            return;
        }
        assert!(
            t0.elapsed().as_secs() < 120,
            "no {rows} rows in the run log of {}",
            dir.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

fn signal(child: &std::process::Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap()
        .success();
    assert!(ok, "could not send SIG{sig}");
}

/// Checks the outputs of an interrupted campaign: every file there, the statistics over the
/// longest completed prefix of run indices (all rows of 0..end present), fewer rows than planned.
fn interrupted_outputs_are_consistent(out: &Path, planned: usize) -> usize {
    let rows = runs_csv(out);
    let n = rows.len();
    assert!(n < planned, "{n} of {planned} runs kept");
    let s = json(&out.join("summary.json"));
    assert_eq!(s["interrupted"], true);
    assert_eq!(s["runs_done"], n);
    let [a, b] = [0, 1].map(|i| s["statistics_range"][i].as_u64().unwrap());
    assert_eq!(a, 0);
    let runs: Vec<u64> = rows.iter().map(|r| r["run"].parse().unwrap()).collect();
    assert!(runs.windows(2).all(|w| w[0] < w[1]), "runs.csv not sorted");
    assert_eq!(&runs[..b as usize], &(0..b).collect::<Vec<_>>()[..]);
    assert_ne!(
        runs.get(b as usize),
        Some(&b),
        "a longer completed prefix than {b}"
    );
    assert_eq!(s["statistics_runs"], b);
    // The success rate is the tracked fraction of that prefix, counted from runs.csv.
    let tracked = rows[..b as usize]
        .iter()
        .filter(|r| r["outcome"] == "tracked")
        .count();
    if b > 0 {
        let rate = s["success_rate"].as_f64().unwrap();
        assert!(
            (rate - tracked as f64 / b as f64).abs() < 1e-12,
            "success_rate {rate} vs {tracked}/{b} from runs.csv"
        );
    }
    let over = s["statistics_over"].as_str().unwrap();
    assert_eq!(
        over,
        if b as usize == planned {
            "all"
        } else {
            "prefix"
        }
    );
    assert!(!out.join("runs.csv.partial").exists());
    for f in ["runs.parquet", "campaign.md", "campaign.toml", "base.toml"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    n
}

#[test]
fn ctrl_c_writes_what_is_done() {
    let d = tmp("sigint");
    let out = d.join("out");
    let mut child = spawn_campaign(&[
        "robustness-paper",
        "--runs",
        "100000",
        "--threads",
        "1",
        "--out",
        path(&out),
    ]);
    wait_for_log_rows(&out, 1);
    signal(&child, "INT");
    let status = child.wait().unwrap();
    assert_eq!(
        status.code(),
        Some(130),
        "an interrupted campaign exits 130"
    );
    let n = interrupted_outputs_are_consistent(&out, 100000);
    assert!(n > 0);
}

/// SIGTERM (a batch scheduler's stop) and SIGHUP stop like Ctrl-C; SIGKILL loses only the runs in
/// flight; `--resume` (or running again into the same directory) then gives the bytes of an
/// uninterrupted campaign.
#[test]
fn sigterm_and_sigkill_then_resume_give_the_uninterrupted_bytes() {
    let d = tmp("sigterm");
    let args = |out: &Path| {
        vec![
            "roa-attitude".to_string(),
            "--runs".into(),
            "480".into(),
            "--threads".into(),
            "1".into(),
            "--out".into(),
            path(out).into(),
        ]
    };
    let full = d.join("full");
    let a = args(&full);
    succeeds(
        &[
            &["campaign"],
            &a.iter().map(String::as_str).collect::<Vec<_>>()[..],
        ]
        .concat(),
    );

    let out = d.join("out");
    let a = args(&out);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    // SIGTERM: graceful, exit 143 (128 + 15), consistent partial outputs.
    let mut child = spawn_campaign(&a);
    wait_for_log_rows(&out, 1);
    signal(&child, "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143), "SIGTERM exits 143");
    let after_term = interrupted_outputs_are_consistent(&out, 480);
    // Running again into the same directory continues; SIGKILL it after more rows.
    let mut child = spawn_campaign(&a);
    wait_for_log_rows(&out, after_term + 1);
    signal(&child, "KILL");
    child.wait().unwrap();
    let log = std::fs::read_to_string(out.join("runlog.csv")).unwrap();
    assert!(
        log.lines().count() - 1 > after_term,
        "the killed run logged no run"
    );
    // SIGHUP stops gracefully too.
    let mut child = spawn_campaign(&["--resume", path(&out)]);
    wait_for_log_rows(&out, log.lines().count());
    signal(&child, "HUP");
    assert_eq!(child.wait().unwrap().code(), Some(129), "SIGHUP exits 129");
    // Resume to the end: the final outputs are those of the uninterrupted campaign.
    succeeds(&["campaign", "--resume", path(&out)]);
    for f in ["runs.csv", "runs.parquet"] {
        assert!(
            bytes(&full, f) == bytes(&out, f),
            "{f} of the resumed campaign differs"
        );
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["interrupted"], false);
    assert_eq!(s["statistics_over"], "all");
    // A resume of another campaign into it is refused.
    rejects(
        &[
            "campaign",
            "robustness-paper",
            "--runs",
            "480",
            "--out",
            path(&out),
        ],
        &["another campaign"],
    );
    rejects(
        &["campaign", "--resume", path(&out), "--precision", "f32"],
        &["precision"],
    );
}

/// Two signals: the second stops at once (it is sent once the first one's "stopping" line is
/// out), the files are still consistent.
#[test]
fn a_second_signal_stops_at_once_with_consistent_files() {
    use std::io::BufRead;
    let d = tmp("sig2");
    let out = d.join("out");
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args([
            "campaign",
            "robustness-paper",
            "--runs",
            "100000",
            "--threads",
            "2",
            "--out",
            path(&out),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    wait_for_log_rows(&out, 1);
    signal(&child, "INT");
    let mut err = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        if err.read_line(&mut line).unwrap() == 0 {
            break;
        }
        seen.push_str(&line);
        if line.starts_with("stopping:") {
            signal(&child, "INT");
        }
    }
    assert_eq!(child.wait().unwrap().code(), Some(130), "{seen}");
    assert!(seen.contains("stopping:"), "{seen}");
    interrupted_outputs_are_consistent(&out, 100000);
}

/// Resident memory (kB) of a process, from /proc.
fn rss_kb(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let l = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    l.split_whitespace().nth(1)?.parse().ok()
}

/// A 10⁷-run campaign generates its runs lazily: its memory stays bounded (the old engine
/// prepared every run first, ≈ 7.6 KB each, and ignored Ctrl-C meanwhile); `--threads` above the
/// cores is capped. Its final table (≈ 61 GB) is over the default memory limit: refused before
/// the first run unless the limit is raised.
#[test]
fn a_huge_campaign_runs_in_bounded_memory() {
    let d = tmp("huge");
    let out = d.join("out");
    let args = [
        "campaign",
        "robustness-paper",
        "--runs",
        "10000000",
        "--threads",
        "100000",
        "--out",
        path(&out),
    ];
    rejects(
        &args,
        &["`runs`", "hold every run's row", "QUADCTL_MAX_RECORD_MB"],
    );
    assert!(!out.exists());
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .env("QUADCTL_MAX_RECORD_MB", "60000")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    wait_for_log_rows(&out, 1);
    let mut peak = 0;
    let t0 = std::time::Instant::now();
    while t0.elapsed().as_secs_f64() < 5.0 {
        peak = peak.max(rss_kb(child.id()).unwrap_or(0));
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    signal(&child, "TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    assert!(peak < 100_000, "peak RSS {peak} kB over 100 MB");
    interrupted_outputs_are_consistent(&out, 10_000_000);
    let o = succeeds(&[
        "campaign",
        "robustness-paper",
        "--runs",
        "4",
        "--threads",
        "100000",
        "--out",
        path(&d.join("capped")),
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads 100000 is more than"));
}

/// A draw that makes the scenario invalid (a relative normal on the mass that goes negative) is
/// a row `invalid_draw` naming the run, the key and the value; the campaign goes on and counts
/// them apart.
#[test]
fn invalid_draws_are_rows() {
    let d = tmp("invalid-draw");
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "name = \"x\"\nseed = 3\nruns = 40\nbase = \"xian2015\"\nset = [\"sim.t_final_s=2\", \"metrics.steady_window_s=[1.0,2.0]\"]\n[[param]]\nkey = \"plant.mass_kg\"\ndist = { kind = \"normal\", mean = 1.0, std = 0.8 }\nrelative = true\n",
    )
    .unwrap();
    let out = d.join("out");
    succeeds(&["campaign", path(&c), "--out", path(&out)]);
    let rows = runs_csv(&out);
    assert_eq!(rows.len(), 40);
    let bad: Vec<&Row> = rows
        .iter()
        .filter(|r| r["outcome"] == "invalid_draw")
        .collect();
    assert!(
        !bad.is_empty() && bad.len() < 40,
        "{} invalid draws",
        bad.len()
    );
    for r in &bad {
        let f = &r["failure"];
        assert!(
            f.contains(&format!("run {}", r["run"])) && f.contains("plant.mass_kg"),
            "{f}"
        );
        assert!(
            r["param.plant.mass_kg"].parse::<f64>().unwrap() <= 0.0,
            "{r:?}"
        );
    }
    let s = json(&out.join("summary.json"));
    assert_eq!(s["runs_invalid_draw"], bad.len());
    assert_eq!(
        s["runs_started"].as_u64().unwrap() + s["runs_rejected"].as_u64().unwrap(),
        40 - bad.len() as u64
    );
}

/// Merge refuses an --out that is a shard, a shard without summary.json, and shards that do not
/// cover the campaign (naming the missing runs); shard arithmetic never yields an empty or
/// wrapped shard.
#[test]
fn merge_refusals_and_shard_arithmetic() {
    let d = tmp("merge-refusals");
    let run = |name: &str, extra: &[&str]| campaign12(&d, name, extra);
    let s1 = run("s1", &["--shard", "1/3"]);
    let s3 = run("s3", &["--shard", "3/3"]);
    rejects(
        &[
            "campaign",
            "merge",
            path(&s1),
            path(&s3),
            "--out",
            path(&s1),
        ],
        &["one of the shards"],
    );
    // Shards of two precisions are not one campaign (they were merged without a word).
    let s2f = run("s2f", &["--shard", "2/3", "--precision", "f32"]);
    rejects(
        &[
            "campaign",
            "merge",
            path(&s1),
            path(&s2f),
            path(&s3),
            "--out",
            path(&d.join("mixed")),
        ],
        &["batch-f32 engine", "two precisions"],
    );
    // Engines of one precision merge; the label names each once (`batch, scalar, batch` read so).
    let s2s = run("s2s", &["--shard", "2/3", "--engine", "scalar"]);
    let all = d.join("all");
    succeeds(&[
        "campaign",
        "merge",
        path(&s1),
        path(&s2s),
        path(&s3),
        "--out",
        path(&all),
    ]);
    assert_eq!(json(&all.join("summary.json"))["engine"], "batch, scalar");
    // Not over a campaign's run log (a stopped campaign's logged runs were lost).
    let live = run("live", &[]);
    let log = bytes(&live, "runlog.csv");
    rejects(
        &[
            "campaign",
            "merge",
            path(&s1),
            path(&s2s),
            path(&s3),
            "--out",
            path(&live),
        ],
        &["holds a campaign's run log", "--force"],
    );
    assert_eq!(bytes(&live, "runlog.csv"), log);
    let csv1 = bytes(&s1, "runs.csv");
    assert_eq!(csv1, bytes(&s1, "runs.csv"));
    let m = d.join("m");
    rejects(
        &["campaign", "merge", path(&s1), path(&s3), "--out", path(&m)],
        &["missing", "4..8"],
    );
    assert!(!m.join("runs.csv").exists());
    succeeds(&[
        "campaign",
        "merge",
        path(&s1),
        path(&s3),
        "--out",
        path(&m),
        "--allow-missing",
    ]);
    let s = json(&m.join("summary.json"));
    assert_eq!(s["missing_runs"][0][0], 4);
    assert_eq!(s["missing_runs"][0][1], 8);
    assert_eq!(s["interrupted"], false);
    assert_eq!(s["statistics_over"], "prefix");
    assert_eq!(s["statistics_runs"], 4);
    let nosum = d.join("nosum");
    std::fs::create_dir_all(&nosum).unwrap();
    for f in ["campaign.toml", "base.toml", "runs.csv"] {
        std::fs::copy(s3.join(f), nosum.join(f)).unwrap();
    }
    rejects(
        &[
            "campaign",
            "merge",
            path(&s1),
            path(&nosum),
            "--out",
            path(&m),
        ],
        &["no summary.json"],
    );
    rejects(
        &[
            "campaign",
            "robustness-paper",
            "--runs",
            "2",
            "--shard",
            "1/3",
            "--out",
            path(&d.join("empty")),
        ],
        &["no runs"],
    );
}

/// A row of runs.csv: column → value.
type Row = std::collections::BTreeMap<String, String>;

/// The rows of a runs.csv as `column → value` maps.
fn runs_csv(dir: &Path) -> Vec<Row> {
    let mut r = csv::Reader::from_path(dir.join("runs.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            h.iter()
                .cloned()
                .zip(rec.unwrap().iter().map(String::from))
                .collect()
        })
        .collect()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The number at top-level `key` of a JSON file, parsed exactly (serde_json's default float
/// parser may be one ulp off); NaN for null.
fn json_f64(path: &Path, key: &str) -> f64 {
    let text = std::fs::read_to_string(path).unwrap();
    let pat = format!("\n  \"{key}\": ");
    let at = text
        .find(&pat)
        .unwrap_or_else(|| panic!("no {key} in {}", path.display()));
    let v = text[at + pat.len()..]
        .split([',', '\n'])
        .next()
        .unwrap()
        .trim();
    if v == "null" {
        f64::NAN
    } else {
        v.parse().unwrap()
    }
}

/// Replays run `i` of the campaign in `dir` and checks it is that row of runs.csv: the outcome
/// and the metrics, bit for bit.
fn replay_matches(dir: &Path, i: usize, out: &Path, figures: bool) {
    let mut args = vec!["campaign", "replay", path(dir), "--out", path(out), "--run"];
    let n = i.to_string();
    args.push(&n);
    if !figures {
        args.push("--no-figures");
    }
    let o = quadctl(&args);
    let row = runs_csv(dir)
        .into_iter()
        .find(|r| r["run"] == n)
        .expect("the run is in runs.csv");
    let stdout = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        o.status.code(),
        Some(if row["failure"].is_empty() { 0 } else { 2 }),
        "run {i}: {err}"
    );
    assert!(
        stdout.contains(&format!("outcome `{}`", row["outcome"])),
        "run {i}: {stdout} vs outcome {}",
        row["outcome"]
    );
    let m = json(&out.join("summary.json"));
    for k in [
        "ev_norm_rms_window",
        "ez_rms_window_m",
        "t_end_s",
        "time_saturated_s",
        "tau_energy_nm2_s",
    ] {
        let csv: f64 = row[k].parse().unwrap();
        let replay = json_f64(&out.join("summary.json"), k);
        assert!(
            csv.to_bits() == replay.to_bits() || (csv.is_nan() && replay.is_nan()),
            "run {i}, {k}: campaign {csv:e}, replay {replay:e}"
        );
    }
    assert_eq!(m["steps"].to_string(), row["steps"], "run {i}: steps");
    assert_eq!(m["completed"].to_string(), row["completed"], "run {i}");
    assert_eq!(
        m["failure"].as_str().unwrap_or(""),
        row["failure"],
        "run {i}: failure"
    );
    assert!(out.join("timeseries.csv").exists() && out.join("resolved.toml").exists());
    assert_eq!(out.join("figures/fig6_controls.png").exists(), figures);
}

#[test]
fn campaign_reports_rejected_runs_apart_and_replays_any_run() {
    let d = tmp("roa");
    let dir = d.join("roa");
    let o = succeeds(&[
        "campaign",
        "roa-attitude",
        "--runs",
        "100",
        "--out",
        path(&dir),
    ]);
    let rows = runs_csv(&dir);
    let started = rows.iter().filter(|r| r["started"] == "true").count();
    let rejected = rows.iter().filter(|r| r["started"] == "false").count();
    let tracked = rows.iter().filter(|r| r["outcome"] == "tracked").count();
    assert!(rejected > 0 && started > tracked, "{rejected} rejected");
    // A rejected run never flew: no steps, not completed, the guard's name and message.
    for r in rows.iter().filter(|r| r["started"] == "false") {
        assert!(r["steps"] == "0" && r["completed"] == "false", "{r:?}");
        assert_eq!(r["failure_guard"], r["outcome"]);
        assert!(r["failure"].contains("initial"), "{r:?}");
    }
    let s = json(&dir.join("summary.json"));
    let n = |k: &str| s[k].as_u64().unwrap() as usize;
    assert_eq!(n("runs_started"), started);
    assert_eq!(n("runs_rejected"), rejected);
    assert_eq!(n("runs_started") + n("runs_rejected"), n("runs_done"));
    assert_eq!(n("tracked"), tracked);
    let rate = |k: &str| json_f64(&dir.join("summary.json"), k);
    assert_eq!(rate("success_rate"), tracked as f64 / 100.0);
    assert_eq!(
        rate("success_rate_started"),
        tracked as f64 / started as f64
    );
    assert_eq!(rate("start_rate"), started as f64 / 100.0);
    let ci = &s["success_ci95_started"];
    let r = tracked as f64 / started as f64;
    assert!(ci[0].as_f64().unwrap() < r && r < ci[1].as_f64().unwrap());
    let rejected_by_outcome: u64 = s["outcomes_rejected"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(rejected_by_outcome as usize, rejected);
    let line = String::from_utf8_lossy(&o.stdout);
    assert!(
        line.contains(&format!("{started} of 100 started")) && line.contains("of those tracked"),
        "{line}"
    );
    let md = std::fs::read_to_string(dir.join("campaign.md")).unwrap();
    assert!(md.contains("rejected before t = 0") && md.contains("runs that flew"));
    assert!(
        std::fs::read_to_string(dir.join("campaign.html"))
            .unwrap()
            .contains("could start")
    );

    replays_any_run(&d, &dir, &rows);
}

/// Replays of the roa campaign in `dir` (rows of its runs.csv): a tracked run (with figures), a
/// run a guard stopped in flight, any other outcome, one without base.toml, a rejected one, and
/// bad input.
fn replays_any_run(d: &Path, dir: &Path, rows: &[Row]) {
    let first = |f: &dyn Fn(&Row) -> bool| {
        rows.iter()
            .find(|r| f(r))
            .map(|r| r["run"].parse::<usize>().unwrap())
            .expect("such a run in the first 100")
    };
    let tracked_run = first(&|r| r["outcome"] == "tracked");
    replay_matches(dir, tracked_run, &d.join("r-tracked"), true);
    let stopped = first(&|r| r["started"] == "true" && r["completed"] == "false");
    replay_matches(dir, stopped, &d.join("r-stopped"), false);
    let other = first(&|r| r["started"] == "true" && r["outcome"] == "not_tracked");
    replay_matches(dir, other, &d.join("r-other"), false);

    // Without base.toml (older outputs) a preset base is resolved again.
    let bare = d.join("bare");
    std::fs::create_dir_all(&bare).unwrap();
    for f in ["campaign.toml", "runs.csv"] {
        std::fs::copy(dir.join(f), bare.join(f)).unwrap();
    }
    replay_matches(&bare, other, &d.join("r-bare"), false);

    // A rejected run: exit 2, the reason, and its configuration to look at.
    let rej = first(&|r| r["started"] == "false");
    let out = d.join("r-rejected");
    let o = quadctl(&[
        "campaign",
        "replay",
        path(dir),
        "--run",
        &rej.to_string(),
        "--out",
        path(&out),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("rejected before t = 0") && err.contains(&rows[rej]["outcome"]),
        "{err}"
    );
    assert!(out.join("resolved.toml").exists());

    // Bad input: an index out of range, a directory that is not a campaign, a missing --run.
    rejects(
        &[
            "campaign",
            "replay",
            path(dir),
            "--run",
            "100",
            "--out",
            path(&d.join("x")),
        ],
        &["--run 100 is out of range", "0 … 99"],
    );
    rejects(
        &[
            "campaign",
            "replay",
            path(&d.join("r-tracked")),
            "--run",
            "0",
            "--out",
            path(&d.join("x")),
        ],
        &["not a campaign output"],
    );
    rejects(&["campaign", "replay", path(dir), "--out", "x"], &["--run"]);
    assert!(!d.join("x").exists(), "a refused replay writes nothing");
}

const HUGE_FORCE: &str = "disturbance.force_z_n={kind=\"sinusoid\",amplitude=1e300,freq_rad_s=1.0}";
const SHORT: [&str; 6] = [
    "--set",
    "sim.t_final_s=1",
    "--set",
    "metrics.steady_window_s=[0.5,1.0]",
    "--set",
    "metrics.settle_after_s=0.5",
];

/// Expects exit 2 (a guard stopped a run), every `needle` on stderr, and no panic.
fn stopped(o: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` not in: {err}");
    }
}

/// Issue 9 item 8: `compare` exits 2 when a guard stopped a run, says which and why, and still
/// writes every output; the SO(3) law flies through 180° (item 5) and is not stopped.
#[test]
fn compare_exits_2_when_a_guard_stopped_a_run() {
    let d = tmp("compare-guard");
    let out = d.join("out");
    let mut args = vec![
        "compare",
        "xian2015",
        "--controllers",
        "pd-fullstate,geometric-so3",
        "--no-figures",
        "--out",
        path(&out),
        "--set",
        HUGE_FORCE,
    ];
    args.extend(SHORT);
    let o = quadctl(&args);
    stopped(
        &o,
        &["pd-fullstate", "geometric-so3", "diverged", "at t = "],
    );
    assert!(out.join("compare.csv").exists() && out.join("compare.md").exists());
    // The reproducer of item 5: a yaw spin through 180° under the SO(3) law completes.
    let out2 = d.join("out2");
    let mut args = vec![
        "compare",
        "xian2015",
        "--controllers",
        "geometric-so3",
        "--no-figures",
        "--set",
        "initial.q=[0.08715574274765814,0.0,0.0,0.9961946980917455]",
        "--set",
        "initial.omega_rad_s=[0.0,0.0,6.0]",
        "--out",
        path(&out2),
    ];
    args.extend(SHORT);
    let o = quadctl(&args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Issue 9 item 8: `sweep` exits 2 when a guard stopped a point, naming the point.
#[test]
fn sweep_exits_2_when_a_guard_stopped_a_point() {
    let d = tmp("sweep-guard");
    let out = d.join("out");
    let mut args = vec![
        "sweep",
        "xian2015",
        "--param",
        "disturbance.force_z_n.amplitude=4.0,1e300",
        "--out",
        path(&out),
    ];
    args.extend(SHORT);
    let o = quadctl(&args);
    stopped(&o, &["disturbance.force_z_n.amplitude=1e300", "diverged"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("amplitude=4.0"), "{err}");
    assert!(out.join("sweep.csv").exists());
}

/// Issue 9 item 8: `reproduce` exits 2 when a guard stopped a run, after writing the report.
#[test]
fn reproduce_exits_2_when_a_guard_stopped_a_run() {
    let d = tmp("repro-guard");
    let mut args = vec![
        "reproduce",
        "--no-figures",
        "--out",
        path(&d),
        "--set",
        HUGE_FORCE,
    ];
    args.extend(SHORT);
    let o = quadctl(&args);
    stopped(&o, &["xian2015-literal", "xian2015-realistic", "diverged"]);
    assert!(d.join("report.md").exists() && d.join("xian2015").join("summary.json").exists());
}

#[test]
fn a_run_shorter_than_the_metrics_window_says_what_was_not_computed() {
    let d = tmp("short-window");
    let o = quadctl(&[
        "run",
        "xian2015",
        "--no-figures",
        "--set",
        "sim.t_final_s=3",
        "--out",
        path(&d),
    ]);
    assert!(o.status.success(), "{o:?}");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not computed") && err.contains("ev_norm_rms_window"),
        "{err}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    let m = s.get("metrics").unwrap_or(&s);
    assert!(m["ev_norm_rms_window"].is_null());
    let why = m["not_computed"]["ev_norm_rms_window"].as_str().unwrap();
    assert!(why.contains("outside the run"), "{why}");
    // A run that covers the window has nothing to say.
    let full = quadctl(&[
        "run",
        "xian2015",
        "--no-figures",
        "--out",
        path(&d.join("full")),
    ]);
    assert!(!String::from_utf8_lossy(&full.stderr).contains("not computed"));
}

/// `--precision f32`: the F32x8 batch and the width-1 f32 runs give the same rows, which are not
/// the f64 rows (the loop really runs in f32), and `summary.json` names the engine; a campaign
/// on the realistic preset (noisy sensors, lagged limited rotors) gives the same rows on the
/// lock-step and the scalar engine; a continuous-mode campaign in f32 is a clear error.
#[test]
fn f32_campaigns_and_realistic_campaigns_run_lock_step() {
    let d = tmp("f32-campaign");
    let b = campaign12(&d, "b32", &["--precision", "f32"]);
    let s = campaign12(&d, "s32", &["--precision", "f32", "--engine", "scalar"]);
    let b64 = campaign12(&d, "b64", &[]);
    assert_eq!(bytes(&b, "runs.csv"), bytes(&s, "runs.csv"));
    assert_ne!(bytes(&b, "runs.csv"), bytes(&b64, "runs.csv"));
    let engine = |dir: &Path| json(&dir.join("summary.json"))["engine"].clone();
    assert_eq!(engine(&b), "batch-f32");
    assert_eq!(engine(&s), "scalar-f32");

    let file = d.join("realistic.toml");
    std::fs::write(
        &file,
        r#"name = "realistic-mass"
description = "the realistic loop over ±20 % mass"
seed = 5
runs = 8
base = "xian2015-realistic"
set = ["sim.t_final_s=3", "metrics.steady_window_s=[2.0, 3.0]", "metrics.settle_after_s=2.0"]

[[param]]
key = "plant.mass_kg"
dist = { kind = "uniform", low = 0.8, high = 1.2 }
relative = true
"#,
    )
    .unwrap();
    let run = |name: &str, engine: &str| {
        let out = d.join(name);
        succeeds(&[
            "campaign",
            path(&file),
            "--engine",
            engine,
            "--out",
            path(&out),
        ]);
        out
    };
    let (rb, rs) = (run("rb", "batch"), run("rs", "scalar"));
    assert_eq!(bytes(&rb, "runs.csv"), bytes(&rs, "runs.csv"));

    let cont = d.join("continuous.toml");
    // The paper's preset runs the law in continuous time: lock-step too, in f64 and in f32,
    // each the bytes of its runs one by one.
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("\"xian2015-realistic\"", "\"xian2015\"")
        .replace("sim.t_final_s=3", "sim.t_final_s=1")
        .replace("[2.0, 3.0]", "[0.5, 1.0]")
        .replace("settle_after_s=2.0", "settle_after_s=0.5");
    std::fs::write(&cont, text).unwrap();
    let run = |name: &str, args: &[&str]| {
        let out = d.join(name);
        let mut a = vec!["campaign", path(&cont), "--out", path(&out)];
        a.extend_from_slice(args);
        succeeds(&a);
        drop(a);
        out
    };
    let (cb, cs) = (run("cb", &[]), run("cs", &["--engine", "scalar"]));
    assert_eq!(bytes(&cb, "runs.csv"), bytes(&cs, "runs.csv"));
    let (cb32, cs32) = (
        run("cb32", &["--precision", "f32"]),
        run("cs32", &["--precision", "f32", "--engine", "scalar"]),
    );
    assert_eq!(bytes(&cb32, "runs.csv"), bytes(&cs32, "runs.csv"));
    assert_ne!(bytes(&cb32, "runs.csv"), bytes(&cb, "runs.csv"));
    assert_eq!(engine(&cb32), "batch-f32");
    // A gain valid in f64 that overflows f32 is refused before any run, not a panic.
    let big = d.join("big.toml");
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("set = [", "set = [\"controller.k2=1e39\", ");
    std::fs::write(&big, text).unwrap();
    let out = d.join("big32");
    rejects(
        &[
            "campaign",
            path(&big),
            "--precision",
            "f32",
            "--out",
            path(&out),
        ],
        &["f32", "precision"],
    );
}

/// A run whose time series would not fit the memory limit is refused before it starts, with the
/// estimate (it reserved 53 GB for `sim.t_final_s=1e5`).
#[test]
fn a_long_run_is_refused_up_front_with_an_estimate() {
    let d = tmp("long-run");
    let out = d.join("out");
    rejects_set(
        path(&out),
        "sim.t_final_s=1e5",
        &["would need", "GB", "QUADCTL_MAX_RECORD_MB"],
    );
    assert!(!out.exists(), "a refused run writes nothing");
    // The estimate against a run that is recorded: a 2-s run refused under a 1-MiB limit names
    // its rows and bytes; flown, it records that many rows (the estimate's 2 spare rows are an
    // off-grid final row and the initial one), and its bytes are rows × columns × 8.
    let set = [
        "--set",
        "sim.t_final_s=2",
        "--set",
        "metrics.steady_window_s=[1.0,2.0]",
    ];
    let small = d.join("small");
    let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["run", "xian2015", "--no-figures", "--out", path(&small)])
        .args(set)
        .env("QUADCTL_MAX_RECORD_MB", "1")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let msg = String::from_utf8_lossy(&o.stderr).into_owned();
    let num = |before: &str| -> f64 {
        let head = &msg[..msg
            .find(before)
            .unwrap_or_else(|| panic!("no `{before}` in {msg}"))];
        let word = head.trim_end().rsplit([' ', '(', '≈']).next().unwrap();
        word.parse()
            .unwrap_or_else(|_| panic!("`{word}` before `{before}` in {msg}"))
    };
    let (rows, cols, mb) = (num(" rows"), num(" columns"), num(" MB of memory"));
    assert!((mb - rows * cols * 8.0 / 1e6).abs() < 0.05, "{msg}");
    // The 1-MiB limit, in decimal MB.
    assert!((num(" MB; shorten") - 1.048576).abs() < 0.05, "{msg}");
    let mut args = vec!["run", "xian2015", "--no-figures", "--out", path(&small)];
    args.extend(set);
    succeeds(&args);
    let recorded = std::fs::read_to_string(small.join("timeseries.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(
        (recorded as f64) <= rows && rows <= recorded as f64 + 2.0,
        "estimate {rows} rows, recorded {recorded}"
    );
}

#[test]
fn a_position_loop_started_tilted_names_the_measured_tilt_and_its_guard() {
    // Rolled 80° at t = 0 on a trajectory: the loop's own guard on the measured tilt (60° + 15°)
    // stops it, naming the tilt; the attitude law's thrust guard of (67) (84°) is not the
    // loop's and is not cited. A run stopped before its first step shows no time per step.
    let d = tmp("tilted-loop");
    let out = d.join("o");
    let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
    let o = quadctl(&[
        "run",
        "figure8",
        "--set",
        &format!("initial.q=[{c},{s},0,0]"),
        "--out",
        path(&out),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("measured tilt 80.00° beyond the position loop's guard 75.00°")
            && !err.contains("(67)")
            && !err.contains("ns/step"),
        "{err}"
    );
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(summary.contains("\"body_tilt\""), "{summary}");
    // A wider margin flies it (no guard of (67) inside the loop).
    let o = quadctl(&[
        "run",
        "figure8",
        "--set",
        &format!("initial.q=[{c},{s},0,0]"),
        "--set",
        "controller.position.guard_body_tilt_margin_deg=25",
        "--set",
        "sim.t_final_s=0.05",
        "--out",
        path(&d.join("p")),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_claim_whose_metric_was_not_computed_does_not_hold() {
    // A 0.5 s run: the settled metrics (t ≥ 5 s) and the steady window's are not computed;
    // their placeholders (±inf) used to pass the bounds ("u settles < 26 N: OK -inf N").
    let d = tmp("short-claims");
    let o = succeeds(&[
        "reproduce",
        "--out",
        path(&d.join("r")),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.5",
    ]);
    let md = std::fs::read_to_string(d.join("r/report.md")).unwrap();
    for claim in [
        "τ settles < 1 N·m",
        "u settles < 26 N",
        "NN outputs bounded",
    ] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {claim}")))
            .unwrap_or_else(|| panic!("no row for {claim}: {md}"));
        assert!(
            !row.contains("**holds**") && row.contains("not computed"),
            "{row}"
        );
    }
    assert!(!md.contains("inf N"), "{md}");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(!out.contains("OK -inf"), "{out}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn man_pages_do_not_replace_a_users_file() {
    let d = tmp("man");
    let mine = d.join("quadctl-run.1");
    std::fs::write(&mine, "MY NOTES\n").unwrap();
    let o = quadctl(&["man", "--out", path(&d)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("quadctl-run.1") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(std::fs::read_to_string(&mine).unwrap(), "MY NOTES\n");
    assert!(
        !d.join("quadctl.1").exists(),
        "a page was written before the refusal"
    );
    // Its own pages are replaced without --force; the user's with it.
    succeeds(&["man", "--out", path(&d), "--force"]);
    succeeds(&["man", "--out", path(&d)]);
    assert!(
        std::fs::read_to_string(&mine)
            .unwrap()
            .contains(".TH quadctl-run 1")
    );
    let _ = std::fs::remove_dir_all(&d);
}
