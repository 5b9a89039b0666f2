//! What outputs record: a metric over nothing is not computed, a run log with CR LF line ends
//! resumes whole, sweep and compare name what they flew, a campaign stopped at once stays
//! resumable, a shard stopped before its first run merges as missing.

use super::habits::{ok, p, refused, tmp};

const SHORT: [&str; 8] = [
    "--set",
    "sim.t_final_s=1.5",
    "--set",
    "metrics.steady_window_s=[1,1.5]",
    "--set",
    "sim.lowpass_hz=2",
    "--set",
    "metrics.settle_after_s=1",
];

fn json(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A run that ends before `metrics.omega_after_s` has no rate after it: null and not computed
/// (it read [0, 0, 0], and reproduce said "max |ω| is 0.0°/s as in the paper").
#[test]
fn the_rate_after_a_time_the_run_never_reaches_is_not_computed() {
    let d = tmp("recorded-omega");
    let out = d.join("o");
    let mut a = vec!["run", "xian2015", "-o", p(&out), "-q", "--no-figures"];
    a.extend(SHORT);
    let o = ok(&a);
    let s = json(&out.join("summary.json"));
    assert_eq!(
        s["omega_max_abs_after_deg_s"],
        serde_json::json!([null, null, null]),
        "{s}"
    );
    assert!(
        s["not_computed"]["omega_max_abs_after_deg_s"]
            .as_str()
            .unwrap()
            .contains("metrics.omega_after_s = 2 s is after the end of the run"),
        "{s}"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("omega_max_abs_after_deg_s"));
    let rep = d.join("rep");
    let mut a = vec!["reproduce", "-o", p(&rep), "-q", "--no-figures"];
    a.extend(SHORT);
    let _ = super::habits::quadctl(&a);
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(!md.contains("0.0°/s as in the paper"), "{md}");
    assert!(md.contains("t ≥ 2 s: not computed"), "{md}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A run log whose line ends were converted to CR LF: `--resume` keeps every row (it counted
/// the last one done, cut it, and exited 130 as if interrupted).
#[test]
fn a_run_log_with_crlf_line_ends_resumes_whole() {
    let d = tmp("recorded-crlf");
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "name = \"c\"\nseed = 1\nruns = 6\nbase = \"xian2015\"\nset = [\"sim.t_final_s=1\", \"metrics.steady_window_s=[0.5,1]\", \"metrics.settle_after_s=0.5\", \"sim.lowpass_hz=2\"]\n",
    )
    .unwrap();
    let a = d.join("a");
    ok(&["-q", "campaign", p(&c), "-o", p(&a)]);
    for all_lines in [false, true] {
        let b = d.join(format!("b{all_lines}"));
        std::fs::create_dir_all(&b).unwrap();
        for e in std::fs::read_dir(&a).unwrap() {
            let e = e.unwrap();
            if e.file_type().unwrap().is_file() {
                std::fs::copy(e.path(), b.join(e.file_name())).unwrap();
            }
        }
        let log = std::fs::read_to_string(b.join("runlog.csv")).unwrap();
        let crlf = if all_lines {
            log.replace('\n', "\r\n")
        } else {
            format!("{}\r\n", log.strip_suffix('\n').unwrap())
        };
        std::fs::write(b.join("runlog.csv"), crlf).unwrap();
        ok(&["-q", "campaign", "--resume", p(&b)]);
        assert_eq!(
            std::fs::read(a.join("runs.csv")).unwrap(),
            std::fs::read(b.join("runs.csv")).unwrap()
        );
        let s = json(&b.join("summary.json"));
        assert_eq!(s["interrupted"], false, "{s}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// sweep.json/.md and compare.json/.md say the scenario, the overrides, the vehicle and the
/// version (a sweep directory named none of them).
#[test]
fn sweep_and_compare_say_what_they_flew() {
    let d = tmp("recorded-given");
    let out = d.join("s");
    let mut a = vec![
        "sweep",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--param",
        "controller.k2=10,30",
        "--set",
        "controller.k1z_n=12",
    ];
    a.extend(SHORT);
    ok(&a);
    let s = json(&out.join("sweep.json"));
    assert_eq!(s["scenario"], "xian2015");
    assert!(
        s["given"]["set"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!("controller.k1z_n=12"))
    );
    assert_eq!(s["given"]["vehicle"], serde_json::Value::Null);
    assert!(s["quadctl_version"].is_string());
    let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert!(
        md.contains("# quadctl sweep — `controller.k2` on `xian2015`"),
        "{md}"
    );
    assert!(md.contains("`controller.k1z_n=12`"), "{md}");
    let out = d.join("c");
    let mut a = vec![
        "compare",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--controllers",
        "xian2015-ofb",
        "--set",
        "controller.k2=30",
    ];
    a.extend(SHORT);
    ok(&a);
    let s = json(&out.join("compare.json"));
    assert!(
        s["given"]["set"]
            .as_array()
            .unwrap()
            .contains(&serde_json::json!("controller.k2=30"))
    );
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        md.contains("**Flown with** `--set`") && md.contains("`controller.k2=30`"),
        "{md}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A signal as soon as the campaign starts (before its first files were written it killed it
/// by the default action, leaving a half-made --out that --resume refused): the output is
/// complete, marked interrupted, and resumes.
#[test]
fn a_campaign_signalled_at_once_is_resumable() {
    let d = tmp("recorded-early");
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "name = \"c\"\nseed = 1\nruns = 8\nbase = \"xian2015\"\nset = [\"sim.t_final_s=1\", \"metrics.steady_window_s=[0.5,1]\", \"metrics.settle_after_s=0.5\", \"sim.lowpass_hz=2\"]\n",
    )
    .unwrap();
    let reference = d.join("ref");
    ok(&["-q", "campaign", p(&c), "-o", p(&reference)]);
    for (k, delay_ms) in [0u64, 2, 4, 6, 8, 10, 15].into_iter().enumerate() {
        let out = d.join(format!("o{k}"));
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args(["-q", "campaign", p(&c), "-o", p(&out)])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        let _ = std::process::Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status();
        let _ = child.wait().unwrap();
        // Nothing, or an output the same command completes.
        if out.exists() {
            ok(&["-q", "campaign", p(&c), "-o", p(&out)]);
            assert_eq!(
                std::fs::read(reference.join("runs.csv")).unwrap(),
                std::fs::read(out.join("runs.csv")).unwrap(),
                "after a signal at {delay_ms} ms"
            );
        }
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A shard stopped before its first run (its runs.csv has no metric columns) is a shard whose
/// runs are missing, not "a damaged runs.csv".
#[test]
fn a_shard_stopped_before_its_first_run_merges_as_missing() {
    let d = tmp("recorded-empty-shard");
    let c = d.join("c.toml");
    let write = |t: &str, w: &str| {
        std::fs::write(
            &c,
            format!(
                "name = \"c\"\nseed = 1\nruns = 6\nbase = \"xian2015\"\nset = [\"controller.mode=\\\"sampled\\\"\", \"controller.rate_hz=1000\", \"sim.step_s=1e-3\", \"sim.record_rate_hz=100\", \"sim.lowpass_hz=5\", \"sim.t_final_s={t}\", \"metrics.steady_window_s={w}\"]\n"
            ),
        )
        .unwrap()
    };
    write("600", "[300,600]");
    let s2 = d.join("s2");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["-q", "campaign", p(&c), "-o", p(&s2), "--shard", "2/3"])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while !s2.join("runlog.csv").exists() {
        assert!(t.elapsed().as_secs() < 60, "the campaign did not start");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    for _ in 0..2 {
        let _ = std::process::Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status();
        std::thread::sleep(std::time::Duration::from_millis(30));
    }
    let _ = child.wait().unwrap();
    let runs = std::fs::read_to_string(s2.join("runs.csv")).unwrap();
    assert_eq!(runs.lines().count(), 1, "a run finished: {runs}");
    // The other shards, flown whole with the same campaign (the run log's files must match).
    let (s1, s3) = (d.join("s1"), d.join("s3"));
    // A short horizon would be another campaign: fly shards 1 and 3 of the same one, cut short
    // by nothing but their size (2 runs each, 600 s sampled at 1 kHz: about a second each).
    ok(&["-q", "campaign", p(&c), "-o", p(&s1), "--shard", "1/3"]);
    ok(&["-q", "campaign", p(&c), "-o", p(&s3), "--shard", "3/3"]);
    let m = d.join("m");
    refused(
        &["campaign", "merge", p(&s1), p(&s2), p(&s3), "-o", p(&m)],
        &["runs 2..4 are missing"],
        &["metric columns"],
    );
    ok(&[
        "-q",
        "campaign",
        "merge",
        p(&s1),
        p(&s2),
        p(&s3),
        "-o",
        p(&m),
        "--allow-missing",
    ]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A scenario file's relative CSV trajectory is read beside the file by `sweep` as by `run` (the
/// sweep read it from the working directory, and flew another file of the same name there).
#[test]
fn a_sweep_reads_a_scenario_files_trajectory_beside_it() {
    let d = tmp("recorded-sweep-csv");
    let (files, cwd) = (d.join("files"), d.join("cwd"));
    std::fs::create_dir_all(&files).unwrap();
    std::fs::create_dir_all(&cwd).unwrap();
    let step = super::habits::quadctl(&["show", "step"]);
    let mut text = String::from_utf8_lossy(&step.stdout).into_owned();
    let start = text.find("[reference]").unwrap();
    let end = text[start + 1..]
        .find("\n[")
        .map_or(text.len(), |e| start + 1 + e);
    text.replace_range(
        start..end,
        "[reference]\nkind = \"csv\"\npath = \"t.csv\"\n",
    );
    std::fs::write(files.join("s.toml"), &text).unwrap();
    std::fs::write(files.join("t.csv"), "t,x,y,z,yaw\n0,0,0,1,0\n2,0,0,1,0\n").unwrap();
    // A decoy in the working directory: 3 m away.
    std::fs::write(cwd.join("t.csv"), "t,x,y,z,yaw\n0,3,0,1,0\n2,3,0,1,0\n").unwrap();
    let run_in = |args: &[&str]| {
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .current_dir(&cwd)
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let sc = files.join("s.toml");
    let short = [
        "--set",
        "sim.t_final_s=2",
        "--set",
        "metrics.steady_window_s=[1,2]",
        "--set",
        "metrics.settle_after_s=1",
    ];
    let mut a = vec![
        "run",
        p(&sc),
        "-o",
        "r",
        "-q",
        "--no-figures",
        "--set",
        "controller.k2=20",
    ];
    a.extend(short);
    run_in(&a);
    let mut a = vec![
        "sweep",
        p(&sc),
        "-o",
        "s",
        "-q",
        "--param",
        "controller.k2=20",
        "--metrics",
        "pos_err_max_m",
    ];
    a.extend(short);
    run_in(&a);
    let run = json(&cwd.join("r/summary.json"));
    let sweep = json(&cwd.join("s/sweep.json"));
    assert_eq!(
        run["pos_err_max_m"], sweep["points"][0]["metrics"]["pos_err_max_m"],
        "{run} {sweep}"
    );
    assert!(run["pos_err_max_m"].as_f64().unwrap() < 1.0);
    std::fs::remove_dir_all(&d).unwrap();
}
