//! `quadctl tune`: its files, their reproducibility, the tuned scenario flown by `quadctl run`,
//! and a clear error for a bad key.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn quadctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .output()
        .expect("quadctl runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadctl-tune-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

const SHORT: &[&str] = &[
    "--set",
    "sim.t_final_s=3",
    "--set",
    "metrics.steady_window_s=[2.0,3.0]",
    "--set",
    "metrics.settle_after_s=2.0",
];

fn tune(out: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "tune",
        "xian2015",
        "--params",
        "controller.k2=1:60,controller.k1z_n=0.5:30",
        "--set",
        "controller.k2=2",
        "--set",
        "controller.k1z_n=1",
        "--max-iters",
        "3",
        "--out",
        path(out),
    ];
    args.extend_from_slice(SHORT);
    args.extend_from_slice(extra);
    quadctl(&args)
}

#[test]
fn tune_writes_reproducible_outputs_and_a_runnable_scenario() {
    let dir = tmp("ok");
    let (a, b) = (dir.join("a"), dir.join("b"));
    for out in [&a, &b] {
        let o = tune(out, &["--draws", "2", "--stat", "max"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(stdout.contains("| **total** |"), "{stdout}");
    }
    for f in quadctl_report::tune_outputs::FILES {
        let (x, y) = (std::fs::read(a.join(f)), std::fs::read(b.join(f)));
        let x = x.unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(!x.is_empty(), "{f} is empty");
        assert_eq!(x, y.unwrap(), "{f} differs between two identical runs");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("tune.json")).unwrap()).unwrap();
    let (start, tuned) = (
        json["start"]["total"].as_f64().unwrap(),
        json["tuned"]["total"].as_f64().unwrap(),
    );
    assert!(tuned <= start && tuned.is_finite(), "{start} -> {tuned}");
    assert_eq!(json["tuned"]["runs"], 2);
    assert_eq!(json["params"][0]["key"], "controller.k2");
    let csv = std::fs::read_to_string(a.join("convergence.csv")).unwrap();
    assert!(csv.starts_with("iter,evaluations,best_cost,controller.k2,controller.k1z_n\n"));
    assert_eq!(
        csv.lines().count(),
        1 + 1 + json["iterations"].as_u64().unwrap() as usize
    );

    // The tuned scenario flies with `quadctl run`, with the tuned gains.
    let run = dir.join("run");
    let o = quadctl(&[
        "run",
        path(&a.join("tuned.toml")),
        "--out",
        path(&run),
        "--no-figures",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resolved = std::fs::read_to_string(run.join("resolved.toml")).unwrap();
    let k2 = json["params"][0]["tuned"].as_f64().unwrap();
    assert!(
        resolved.contains(&format!("k2 = {k2:?}")),
        "k2 = {k2} not in {resolved}"
    );
}

#[test]
fn a_bad_key_exits_1_naming_it() {
    let dir = tmp("bad");
    let o = quadctl(&[
        "tune",
        "xian2015",
        "--params",
        "controller.k2,controller.nope=1:2",
        "--out",
        path(&dir.join("o")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("controller.nope") && err.contains("no key `nope`"),
        "{err}"
    );
    assert!(!dir.join("o").exists(), "no output for a bad key");
    let o = quadctl(&[
        "tune",
        "xian2015",
        "--params",
        "controller.k2=9:3",
        "--out",
        path(&dir.join("o")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("controller.k2") && err.contains("lo < hi"),
        "{err}"
    );
    let o = quadctl(&[
        "tune",
        "xian2015",
        "--params",
        "controller.k2",
        "--objective",
        "speed=1",
        "--out",
        path(&dir.join("o")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("unknown objective term `speed`"), "{err}");
}

/// The first SIGTERM ends a tune within the runs in flight (it waited for the whole iteration,
/// seconds of a campaign's draws): before the start point's cost is known nothing is written;
/// after it, the best point so far is.
#[test]
fn a_signal_ends_a_tune_within_the_runs_in_flight() {
    use std::io::{BufRead, BufReader};
    use std::time::{Duration, Instant};
    let d = tmp("tune-signal");
    for early in [true, false] {
        let out = d.join(if early { "early" } else { "late" });
        let mut child = Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args([
                "-j",
                "2",
                "tune",
                "xian2015",
                "--params",
                "controller.k2",
                "--campaign",
                "robustness-paper",
                "--draws",
                "64",
                "--max-iters",
                "50",
                "-o",
                path(&out),
            ])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut err = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        if early {
            std::thread::sleep(Duration::from_millis(300));
        } else {
            while !line.contains("started: best cost") {
                line.clear();
                assert!(err.read_line(&mut line).unwrap() > 0, "no start note");
            }
        }
        let sent = Instant::now();
        let ok = Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap()
            .success();
        assert!(ok);
        let status = child.wait().unwrap();
        let took = sent.elapsed();
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
        assert_eq!(status.code(), Some(143), "{rest}");
        assert!(
            took < Duration::from_secs(2),
            "took {took:?} after SIGTERM: {rest}"
        );
        if early {
            assert!(rest.contains("nothing written"), "{rest}");
            assert!(!out.exists());
        } else {
            assert!(rest.contains("best point found so far"), "{rest}");
            assert!(out.join("tuned.toml").is_file() && out.join("tune.json").is_file());
        }
        let left: Vec<_> = std::fs::read_dir(&d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains("quadctl-partial") || n.contains("quadctl-lock"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
    }
}
