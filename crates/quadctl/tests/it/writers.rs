//! Nothing lost: one writer per output directory, never an input written over, a link's target
//! never deleted, an output replaced atomically, and nothing half-done left by a signal.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use super::habits::{SHORT, names, ok, p, paper_campaign, quadctl, refused, run_into, tmp};

fn spawn(args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("quadctl starts")
}

/// Waits (at most 60 s) until `what` holds.
fn wait_for(what: &str, mut f: impl FnMut() -> bool) {
    let t = Instant::now();
    while !f() {
        assert!(t.elapsed() < Duration::from_secs(60), "waited for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The staging directories beside `out`'s name in `dir`.
fn staging(dir: &Path) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| n.contains("quadctl-partial") || n.ends_with(".quadctl-lock"))
        .collect()
}

#[test]
fn a_second_writer_is_refused_and_an_ended_ones_lock_taken_over() {
    let d = tmp("writer");
    let out = d.join("cc");
    let campaign = [
        "campaign",
        "robustness-paper",
        "--runs",
        "600",
        "-o",
        p(&out),
    ];
    let mut child = spawn(&[&["-j", "1"][..], &campaign].concat());
    // Its run log is open once it says "started:".
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("started:") {
        line.clear();
        assert!(err.read_line(&mut line).unwrap() > 0, "no `started:` line");
    }
    let pid = format!("in use by PID {} on ", child.id());
    refused(&campaign, &[&pid, "one command at a time"], &[]);
    refused(&["campaign", "--resume", p(&out)], &[&pid], &[]);
    refused(&["campaign", "--resume", p(&out), "--force"], &[&pid], &[]);
    let mut run = vec!["run", "xian2015", "-o", p(&out), "--force"];
    run.extend(SHORT);
    refused(&run, &[&pid], &[]);
    // The same directory spelled from inside it (`.`, `../cc`) is the same lock.
    for spelling in [".", "../cc"] {
        let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args(["campaign", "--resume", spelling])
            .current_dir(&out)
            .output()
            .unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{spelling}: {e}");
        assert!(e.contains(&pid), "{spelling}: {e}");
    }
    // SIGKILL: its lock stays, naming a process of this host that has ended; a resume takes it
    // over and completes the campaign.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(d.join(".cc.quadctl-lock").is_file());
    ok(&["-q", "campaign", "--resume", p(&out)]);
    let rows = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert_eq!(rows.lines().count(), 601);
    assert_eq!(names(&d), ["cc"], "a lock or staging directory left");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn inputs_and_other_commands_outputs_are_not_written_over() {
    let d = tmp("inputs");
    let cc = d.join("cc");
    paper_campaign(4, &cc);
    let before = names(&cc);
    // A replay into the campaign it replays, or inside it: refused, even with --force.
    for o in [cc.clone(), cc.join("r0")] {
        refused(
            &[
                "campaign",
                "replay",
                p(&cc),
                "--run",
                "0",
                "-o",
                p(&o),
                "--force",
            ],
            &["the input", "choose another --out"],
            &[],
        );
    }
    assert_eq!(names(&cc), before);
    // Another command's output: replaced only with --force.
    let err = refused(&["run", "xian2015", "-o", p(&cc), "-q"], &["--force"], &[]);
    assert!(
        err.contains("holds the output of `quadctl campaign`, not of `quadctl run`"),
        "{err}"
    );
    assert_eq!(names(&cc), before);
    // A merge into one of its shards' directories.
    refused(
        &["campaign", "merge", p(&cc), "-o", p(&cc.join("m"))],
        &["lies inside the input"],
        &[],
    );
    // A scenario file inside the --out it would replace.
    let r = d.join("r");
    assert!(run_into(&r, &[]).status.success());
    let scen = r.join("resolved.toml");
    let mut a = vec!["run", p(&scen), "-o", p(&r), "--force"];
    a.extend(SHORT);
    refused(&a, &["holds the input"], &[]);
    assert!(scen.is_file());
    // A sweep's vehicle file and its points' trajectory files are inputs too (it deleted them;
    // named as files quadctl writes, so that the input check, not the foreign-file one, answers).
    let sw = d.join("sw");
    let sweep = |extra: &[&str]| {
        let mut a = vec![
            "sweep",
            "figure8",
            "-q",
            "-o",
            p(&sw),
            "--set",
            "sim.t_final_s=0.2",
        ];
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    fn strs(v: &[String]) -> Vec<&str> {
        v.iter().map(|s| s.as_str()).collect()
    }
    ok(&strs(&sweep(&["--param", "controller.k2=10,20"])));
    let v = sw.join("sweep.csv.partial");
    std::fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../presets/vehicles/crazyflie2.toml"),
        &v,
    )
    .unwrap();
    refused(
        &strs(&sweep(&[
            "--param",
            "controller.k2=10,20",
            "--vehicle",
            p(&v),
            "--force",
        ])),
        &["holds the input"],
        &[],
    );
    assert!(v.is_file());
    std::fs::remove_file(&v).unwrap();
    let csv = sw.join("runs.csv");
    std::fs::write(&csv, "t,x,y,z\n0,0,0,1\n10,0,0,1\n").unwrap();
    let point = format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv));
    refused(
        &strs(&sweep(&["--param", "controller.k2=10,20", "--set", &point])),
        &["holds the input"],
        &[],
    );
    assert!(csv.is_file());
    // A replay replaces a run's output (a replay is written as `quadctl run` writes); run 0 of
    // this campaign is rejected before t = 0 (exit 2), its configuration written.
    let o = quadctl(&[
        "-q",
        "campaign",
        "replay",
        p(&cc),
        "--run",
        "0",
        "-o",
        p(&r),
        "--no-figures",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let marker = std::fs::read_to_string(r.join(".quadctl-output")).unwrap();
    assert!(marker.contains("(campaign replay)"), "{marker}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_links_target_is_replaced_only_when_quadctl_wrote_it() {
    let d = tmp("links");
    let foreign = d.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("keep.txt"), "mine").unwrap();
    let link = d.join("link");
    std::os::unix::fs::symlink(&foreign, &link).unwrap();
    let err = refused(
        &["run", "xian2015", "-o", p(&link), "--force", "-q"],
        &["symbolic link", "--force does not delete a link's target"],
        &[],
    );
    assert!(err.contains(p(&foreign)), "{err}");
    assert_eq!(names(&foreign), ["keep.txt"]);
    // A link to a run's output: the output is replaced, the link stays a link.
    let own = d.join("own");
    assert!(run_into(&own, &[]).status.success());
    let link2 = d.join("link2");
    std::os::unix::fs::symlink(&own, &link2).unwrap();
    assert!(run_into(&link2, &[]).status.success());
    assert!(
        std::fs::symlink_metadata(&link2)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(own.join("summary.json").is_file());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_replaced_output_never_goes_missing() {
    let d = tmp("atomic");
    let out = d.join("o");
    let short = [
        "run",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--set",
        "sim.t_final_s=0.02",
    ];
    ok(&short);
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let poll = {
        let (stop, marker) = (stop.clone(), out.join(".quadctl-output"));
        std::thread::spawn(move || {
            let (mut polls, mut missing) = (0u64, 0u64);
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                polls += 1;
                if !marker.is_file() {
                    missing += 1;
                }
            }
            (polls, missing)
        })
    };
    for _ in 0..100 {
        ok(&short);
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (polls, missing) = poll.join().unwrap();
    assert!(polls > 1000, "{polls} polls");
    assert_eq!(
        missing, 0,
        "the output was missing in {missing} of {polls} polls"
    );
    assert_eq!(names(&d), ["o"]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_signal_leaves_the_previous_output_and_nothing_else() {
    let d = tmp("signals");
    let out = d.join("o");
    assert!(run_into(&out, &[]).status.success());
    let before = std::fs::read(out.join("summary.json")).unwrap();
    let long = [
        "run",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--set",
        "sim.t_final_s=100",
    ];
    // Eight of each catchable signal, each sent as soon as the staging directory appears (the
    // poll does not sleep): the instants just after it is created, when the command goes on to
    // create directories in it, once left it behind in about one run in six.
    let catchable = [("INT", Some(130)), ("TERM", Some(143)), ("HUP", Some(129))];
    for (sig, code) in catchable
        .iter()
        .flat_map(|s| std::iter::repeat_n(*s, 8))
        .chain([("KILL", None)])
    {
        let mut child = spawn(&long);
        let t = Instant::now();
        while !names(&d).iter().any(|n| n.contains("quadctl-partial")) {
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "waited for the staging directory"
            );
        }
        let k = Command::new("kill")
            .args([format!("-{sig}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(k.success());
        let st = child.wait().unwrap();
        assert_eq!(st.code(), code, "{sig}");
        assert_eq!(
            std::fs::read(out.join("summary.json")).unwrap(),
            before,
            "{sig}"
        );
        if code.is_some() {
            assert!(staging(&d).is_empty(), "{sig}: left {:?}", staging(&d));
        }
    }
    // SIGKILL left its staging directory and lock: the next write beside them removes them.
    assert_eq!(staging(&d).len(), 2, "{:?}", staging(&d));
    assert!(run_into(&out, &[]).status.success());
    assert_eq!(names(&d), ["o"]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_closed_pipe_ends_quietly() {
    for args in [
        &["presets"][..],
        &["show", "controllers"],
        &["schema"],
        &["completions", "bash"],
    ] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader gone before anything is written (`| head -c 0`): every write fails.
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.is_empty(), "{args:?}: {err}");
        use std::os::unix::process::ExitStatusExt;
        assert!(
            o.status.success() || o.status.signal() == Some(libc_sigpipe()),
            "{args:?}: {:?}",
            o.status
        );
    }
}

#[test]
fn a_full_stdout_or_stderr_is_an_error_not_a_panic() {
    let d = tmp("full");
    let full = || {
        std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap()
    };
    let out = d.join("o");
    let run = [
        "run",
        "xian2015",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.5",
    ];
    let mut json = run.to_vec();
    json.push("--json");
    for args in [
        &["presets"][..],
        &["schema"],
        &["show", "xian2015"],
        &["check", "xian2015"],
        &["completions", "bash"],
        &run,
        &json,
    ] {
        // It panicked ("failed printing to stdout: No space left on device", exit 101).
        let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args(args)
            .stdout(full())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains("cannot write"), "{args:?}: {err}");
    }
    // The run's outputs were committed before its summary line failed.
    assert!(out.join("summary.json").is_file());
    assert_eq!(staging(&d), Vec::<String>::new());
    // Bad input with stderr full: exit 1 (the message goes nowhere), not 101.
    let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args([
            "run",
            "xian2015",
            "-o",
            p(&out),
            "--set",
            "plant.mass_kg=-1",
        ])
        .stderr(full())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    std::fs::remove_dir_all(&d).unwrap();
}

/// SIGPIPE's number on Linux.
fn libc_sigpipe() -> i32 {
    13
}

#[test]
fn a_killed_campaign_keeps_its_wall_time_for_the_throughput() {
    let d = tmp("wall");
    let out = d.join("c");
    let mut child = spawn(&[
        "-j",
        "1",
        "campaign",
        "robustness-paper",
        "--runs",
        "5000",
        "-o",
        p(&out),
    ]);
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    while !line.starts_with("started:") {
        line.clear();
        assert!(err.read_line(&mut line).unwrap() > 0, "no `started:` line");
    }
    std::thread::sleep(Duration::from_millis(3500));
    child.kill().unwrap();
    child.wait().unwrap();
    // SIGKILL: no final write; the wall time kept every 2 s is in the run log's metadata.
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runlog.json")).unwrap()).unwrap();
    let wall = meta["wall_seconds"].as_f64().unwrap();
    assert!((1.9..=3.6).contains(&wall), "wall_seconds {wall}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// `path`'s CSV with `edit(row, record)` applied to each data row (0-based), written back.
fn edit_csv(path: &Path, mut edit: impl FnMut(usize, &mut Vec<String>) -> bool) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    let mut w = csv::Writer::from_path(path).unwrap();
    let mut h = header.clone();
    edit(usize::MAX, &mut h);
    w.write_record(&h).unwrap();
    for (i, rec) in r.records().enumerate() {
        let mut rec: Vec<String> = rec.unwrap().iter().map(String::from).collect();
        if edit(i, &mut rec) {
            w.write_record(&rec).unwrap();
        }
    }
    w.flush().unwrap();
}

/// One digit of `v` changed (its last), still a number.
fn flip_digit(v: &str) -> String {
    let k = v.rfind(|c: char| c.is_ascii_digit()).unwrap();
    let d = v.as_bytes()[k] - b'0';
    format!("{}{}{}", &v[..k], (d + 1) % 10, &v[k + 1..])
}

#[test]
fn a_changed_value_in_a_run_log_or_a_shard_is_found_and_named() {
    let d = tmp("damage");
    let col = |path: &Path, name: &str| {
        let text = std::fs::read_to_string(path).unwrap();
        let mut r = csv::Reader::from_reader(text.as_bytes());
        r.headers().unwrap().iter().position(|h| h == name).unwrap()
    };
    // A run log with a flipped digit: `--resume` names the file and the row.
    let c = d.join("c");
    paper_campaign(8, &c);
    let log = c.join("runlog.csv");
    let header = std::fs::read_to_string(&log).unwrap();
    assert!(
        header.lines().next().unwrap().ends_with(",row_fnv1a64"),
        "{header}"
    );
    let k = col(&log, "ev_norm_rms_window");
    edit_csv(&log, |i, rec| {
        if i == 2 {
            rec[k] = flip_digit(&rec[k]);
        }
        true
    });
    refused(
        &["-q", "campaign", "--resume", p(&c)],
        &[
            "runlog.csv",
            "row 3 (line 4 of the file, run `",
            "does not match its check `row_fnv1a64`",
        ],
        &["panicked"],
    );
    // The log of an older quadctl (no check column) still continues, and to the same bytes.
    let fresh = d.join("fresh");
    paper_campaign(8, &fresh);
    std::fs::copy(fresh.join("runlog.csv"), &log).unwrap();
    let last = col(&log, "row_fnv1a64");
    edit_csv(&log, |i, rec| {
        rec.truncate(last);
        i == usize::MAX || i < 5
    });
    ok(&["-q", "campaign", "--resume", p(&c)]);
    for f in ["runs.csv", "runs.parquet"] {
        assert_eq!(
            std::fs::read(c.join(f)).unwrap(),
            std::fs::read(fresh.join(f)).unwrap(),
            "{f}"
        );
    }
    // A shard's runs.csv with a changed value that still reads as a number: merge names the
    // file and the row; the shard's outputs written again from its run log merge.
    for k in [1, 2] {
        ok(&[
            "-q",
            "campaign",
            "robustness-paper",
            "--runs",
            "8",
            "--shard",
            &format!("{k}/2"),
            "-o",
            p(&d.join(format!("s{k}"))),
        ]);
    }
    let csv = d.join("s2/runs.csv");
    let k = col(&csv, "steps");
    edit_csv(&csv, |i, rec| {
        if i == 1 {
            rec[k] = flip_digit(&rec[k]);
        }
        true
    });
    let (s1, s2, m) = (d.join("s1"), d.join("s2"), d.join("m"));
    let merge = ["-q", "campaign", "merge", p(&s1), p(&s2), "-o", p(&m)];
    refused(
        &merge,
        &[
            "s2/runs.csv",
            "does not match the check in",
            "s2/summary.json",
            "row 2 (run 5) differs from the shard's run log",
            "--resume",
        ],
        &["panicked"],
    );
    assert!(!m.exists());
    ok(&["-q", "campaign", "--resume", p(&s2)]);
    ok(&merge);
    assert_eq!(
        std::fs::read(d.join("m/runs.csv")).unwrap(),
        std::fs::read(fresh.join("runs.csv")).unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A signal its parent set to be ignored stays ignored (`nohup quadctl campaign …` keeps running
/// when the terminal hangs up); the others still stop it, with 128 + the signal.
#[test]
fn an_ignored_hangup_stays_ignored() {
    use std::os::unix::process::CommandExt;
    let d = tmp("nohup");
    let out = d.join("c");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_quadctl"));
    cmd.args([
        "-q",
        "-j",
        "1",
        "campaign",
        "robustness-paper",
        "--runs",
        "100000",
        "-o",
        p(&out),
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    // SAFETY: signal(2) only, between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGHUP, libc::SIG_IGN);
            Ok(())
        });
    }
    let mut child = cmd.spawn().unwrap();
    wait_for("the run log", || out.join("runlog.csv").is_file());
    let pid = child.id().to_string();
    let kill = |sig: &str| {
        assert!(
            Command::new("kill")
                .args([format!("-{sig}"), pid.clone()])
                .status()
                .unwrap()
                .success()
        );
    };
    kill("HUP");
    std::thread::sleep(Duration::from_millis(500));
    assert!(child.try_wait().unwrap().is_none(), "SIGHUP stopped it");
    kill("TERM");
    assert_eq!(child.wait().unwrap().code(), Some(143));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A campaign's base scenario inside its --out is an input: `--force` does not delete it.
#[test]
fn a_campaign_does_not_empty_a_directory_holding_its_base_scenario() {
    let d = tmp("campaign-inputs");
    let out = d.join("c");
    std::fs::create_dir_all(&out).unwrap();
    let base = out.join("base-scenario.toml");
    std::fs::write(&base, ok(&["show", "xian2015"]).stdout).unwrap();
    let camp = d.join("camp.toml");
    std::fs::write(
        &camp,
        format!(
            "name = \"mine\"\nseed = 1\nruns = 2\nbase = \"{}\"\n",
            p(&base)
        ),
    )
    .unwrap();
    refused(
        &["campaign", p(&camp), "-o", p(&out), "--force"],
        &["base-scenario.toml"],
        &[],
    );
    assert!(base.is_file(), "the base scenario was deleted");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Every command's output holds only files quadctl writes, so its next run replaces it; a file
/// of the user's anywhere inside, or a home directory's contents, is never deleted, `--force`
/// or not.
#[test]
fn only_files_quadctl_writes_are_ever_deleted() {
    let d = tmp("own-files");
    let o = |n: &str| d.join(n);
    let short = ["--set", "sim.t_final_s=1"];
    let (s1, s2, me, rp) = (o("s1"), o("s2"), o("me"), o("rp"));
    let (cmp, ca) = (o("cmp"), o("ca"));
    let commands: Vec<(&str, Vec<&str>)> = vec![
        ("run", vec!["run", "xian2015"]),
        ("cmp", vec!["compare", "xian2015"]),
        (
            "sw",
            vec!["sweep", "xian2015", "--param", "controller.k2=10,20"],
        ),
        (
            "tu",
            vec![
                "tune",
                "xian2015",
                "--params",
                "controller.k2",
                "--max-iters",
                "2",
                "--set",
                "sim.t_final_s=12",
            ],
        ),
        ("rep", vec!["reproduce"]),
        ("ca", vec!["campaign", "robustness-paper", "--runs", "4"]),
    ];
    for (name, args) in &commands {
        let out = o(name);
        let mut a = args.clone();
        if !matches!(*name, "rep" | "ca" | "tu") {
            a.extend(short);
        }
        a.extend(["-q", "-o", p(&out)]);
        ok(&a);
        // Again: its own output, replaced (a campaign's resumed).
        ok(&a);
    }
    ok(&[
        "-q",
        "campaign",
        "robustness-paper",
        "--runs",
        "4",
        "--shard",
        "1/2",
        "-o",
        p(&s1),
    ]);
    ok(&[
        "-q",
        "campaign",
        "robustness-paper",
        "--runs",
        "4",
        "--shard",
        "2/2",
        "-o",
        p(&s2),
    ]);
    for _ in 0..2 {
        ok(&["-q", "campaign", "merge", p(&s1), p(&s2), "-o", p(&me)]);
        ok(&[
            "-q",
            "campaign",
            "replay",
            p(&ca),
            "--run",
            "1",
            "-o",
            p(&rp),
        ]);
    }
    // A note of the user's inside a compare's scenario folder: refused and kept, with --force.
    std::fs::write(o("cmp").join("paper/notes.md"), "mine").unwrap();
    for force in [&[][..], &["--force"]] {
        let mut a = vec!["compare", "xian2015", "-o", p(&cmp)];
        a.extend(short);
        a.extend(force);
        refused(
            &a,
            &[
                "`paper/notes.md`",
                "quadctl did not write",
                "even with --force",
            ],
            &[],
        );
        let mut a = vec!["run", "xian2015", "-o", p(&cmp), "--force"];
        a.extend(short);
        refused(&a, &["`paper/notes.md`"], &[]);
    }
    assert!(o("cmp/paper/notes.md").exists() && o("cmp/compare.json").exists());
    // Inside `figures` only figures are quadctl's: a note or a folder of the user's there is
    // refused and kept (both were deleted, without --force too).
    let (run_dir, figs) = (o("run"), o("run/figures"));
    assert!(figs.is_dir());
    for (mine, shown) in [
        ("README.txt", "`figures/README.txt`"),
        ("keep/analysis.py", "`figures/keep`"),
    ] {
        let f = figs.join(mine);
        std::fs::create_dir_all(f.parent().unwrap()).unwrap();
        std::fs::write(&f, "mine").unwrap();
        for force in [&[][..], &["--force"]] {
            let mut a = vec!["run", "xian2015", "-o", p(&run_dir)];
            a.extend(short);
            a.extend(force);
            refused(&a, &[shown, "quadctl did not write"], &[]);
        }
        assert!(f.exists());
        std::fs::remove_dir_all(&figs).unwrap();
        std::fs::create_dir(&figs).unwrap();
    }
    // A campaign started afresh with --force does not empty a folder holding a user's file.
    std::fs::write(o("ca/mine.csv"), "1").unwrap();
    refused(
        &[
            "campaign",
            "robustness-paper",
            "--runs",
            "4",
            "-o",
            p(&ca),
            "--force",
        ],
        &["`mine.csv`"],
        &[],
    );
    assert!(o("ca/mine.csv").exists() && o("ca/runlog.csv").exists());
    // A home directory that happens to hold a run's two files (an old quadctl output to the
    // pair rule): nothing deleted.
    let home = o("home");
    std::fs::create_dir_all(home.join(".rustup/toolchains")).unwrap();
    std::fs::write(home.join(".rustup/toolchains/settings.toml"), "x").unwrap();
    std::fs::copy(o("run/summary.json"), home.join("summary.json")).unwrap();
    std::fs::copy(o("run/resolved.toml"), home.join("resolved.toml")).unwrap();
    for force in [&[][..], &["--force"]] {
        let mut a = vec!["run", "xian2015", "-o", p(&home)];
        a.extend(short);
        a.extend(force);
        refused(&a, &["`.rustup/toolchains/settings.toml`"], &[]);
    }
    assert!(home.join(".rustup/toolchains/settings.toml").exists());
    assert_eq!(staging(&d), Vec::<String>::new());
}

/// A damaged base.toml or runlog.json in a campaign's folder is named by its path, and nothing
/// is flown from it (a range beyond the campaign's runs flew 99 runs of a 4-run campaign).
#[test]
fn a_damaged_campaign_file_is_named() {
    let d = tmp("damaged-meta");
    let c = d.join("c");
    paper_campaign(4, &c);
    let runs = std::fs::read(c.join("runs.csv")).unwrap();
    let meta = std::fs::read_to_string(c.join("runlog.json")).unwrap();
    for range in ["[3, 1]", "[0, 99]", "[2, 2]"] {
        let bad = meta.replacen(
            &meta[meta.find('[').unwrap()..=meta.find(']').unwrap()],
            range,
            1,
        );
        std::fs::write(c.join("runlog.json"), bad).unwrap();
        refused(
            &["campaign", "--resume", p(&c)],
            &[
                "runlog.json` is damaged",
                "not a shard of campaign `robustness-paper` (4 runs)",
            ],
            &["shard ?", "started"],
        );
    }
    std::fs::write(c.join("runlog.json"), &meta).unwrap();
    let base = std::fs::read_to_string(c.join("base.toml")).unwrap();
    std::fs::write(c.join("base.toml"), &base[..base.len() / 2]).unwrap();
    let rp = d.join("rp");
    for args in [
        vec!["campaign", "--resume", p(&c)],
        vec!["campaign", "replay", p(&c), "--run", "1", "-o", p(&rp)],
    ] {
        refused(
            &args,
            &[
                "base.toml` (the base scenario campaign `robustness-paper`",
                "damaged",
            ],
            &["started"],
        );
    }
    assert_eq!(std::fs::read(c.join("runs.csv")).unwrap(), runs);
    assert!(!rp.exists());
    // campaign.toml edited since the log began (another seed): resuming mixed two campaigns'
    // rows; refused, and accepted again once restored.
    std::fs::write(c.join("base.toml"), &base).unwrap();
    let camp = std::fs::read_to_string(c.join("campaign.toml")).unwrap();
    assert!(camp.contains("seed = 2015"), "{camp}");
    std::fs::write(
        c.join("campaign.toml"),
        camp.replace("seed = 2015", "seed = 8"),
    )
    .unwrap();
    for args in [
        vec!["campaign", "--resume", p(&c)],
        vec!["campaign", "replay", p(&c), "--run", "1", "-o", p(&rp)],
    ] {
        refused(
            &args,
            &["campaign.toml`, `", "changed since its run log began"],
            &[],
        );
    }
    std::fs::write(c.join("campaign.toml"), &camp).unwrap();
    ok(&["-q", "campaign", "--resume", p(&c)]);
    assert_eq!(std::fs::read(c.join("runs.csv")).unwrap(), runs);
}

/// A campaign's CSV trajectory is one of its inputs: edited after the log began, a resume mixed
/// rows of two trajectories and a replay flew the new one as "run 1"; both are refused, naming
/// the file, and accepted once it is restored.
#[test]
fn an_edited_csv_trajectory_of_a_campaign_is_found() {
    let d = tmp("campaign-csv");
    let csv = d.join("traj.csv");
    let rows = |z: f64| {
        let mut t = String::from("t,x,y,z,yaw\n");
        for i in 0..=20 {
            t.push_str(&format!("{i},{},0,{z},0\n", 0.05 * f64::from(i)));
        }
        t
    };
    std::fs::write(&csv, rows(1.0)).unwrap();
    // The step preset flying the CSV (a path relative to the scenario file).
    let q = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["show", "step"])
        .output()
        .unwrap();
    let mut step = String::from_utf8(q.stdout).unwrap();
    let at = step.find("[reference]").unwrap();
    let end = step[at + 1..]
        .find("\n[")
        .map_or(step.len(), |e| at + 1 + e);
    step.replace_range(
        at..end,
        "[reference]\nkind = \"csv\"\npath = \"traj.csv\"\n",
    );
    std::fs::write(d.join("s.toml"), step).unwrap();
    std::fs::write(
        d.join("c.toml"),
        "name = \"csv\"\nseed = 3\nruns = 4\nbase = \"s.toml\"\nset = [\"sim.t_final_s=2\", \"metrics.steady_window_s=[1,2]\"]\n",
    )
    .unwrap();
    let c = d.join("c");
    ok(&["-q", "campaign", p(&d.join("c.toml")), "-o", p(&c)]);
    let runs = std::fs::read(c.join("runs.csv")).unwrap();
    std::fs::write(&csv, rows(1.5)).unwrap();
    let rp = d.join("rp");
    for args in [
        vec!["campaign", "--resume", p(&c)],
        vec!["campaign", "replay", p(&c), "--run", "1", "-o", p(&rp)],
    ] {
        refused(
            &args,
            &[
                "its CSV trajectory `",
                "traj.csv`",
                "changed since its run log began",
            ],
            &[],
        );
    }
    assert!(!rp.exists());
    std::fs::write(&csv, rows(1.0)).unwrap();
    ok(&["-q", "campaign", "--resume", p(&c)]);
    ok(&[
        "-q",
        "campaign",
        "replay",
        p(&c),
        "--run",
        "1",
        "-o",
        p(&rp),
        "--no-figures",
    ]);
    assert_eq!(std::fs::read(c.join("runs.csv")).unwrap(), runs);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A lock file that is a symbolic link is not written through (the holder's PID was written
/// into the link's target).
#[test]
fn a_symlinked_lock_file_is_refused() {
    let d = tmp("lock-link");
    std::fs::write(d.join("victim.txt"), "precious").unwrap();
    std::os::unix::fs::symlink("victim.txt", d.join(".out.quadctl-lock")).unwrap();
    let out = d.join("out");
    let mut a = vec!["run", "xian2015", "-o", p(&out)];
    a.extend(SHORT);
    refused(&a, &["lock file", "is a symbolic link"], &[]);
    assert_eq!(
        std::fs::read_to_string(d.join("victim.txt")).unwrap(),
        "precious"
    );
    assert!(!out.exists());
}

/// A signal while the previous output is being removed says the new one is complete (it said
/// "stopped by a signal" of a complete output); the next write beside it says what it removes.
#[test]
fn a_signal_while_the_previous_output_is_removed_says_so() {
    let d = tmp("removing");
    let out = d.join("out");
    assert!(run_into(&out, &[]).status.success());
    // Figures by other names (quadctl writes no folder inside `figures`).
    let f = out.join("figures");
    std::fs::create_dir_all(&f).unwrap();
    for i in 0..19_000 {
        std::fs::write(f.join(format!("f{i}.svg")), "").unwrap();
    }
    let mut a = vec!["run", "xian2015", "-o", p(&out)];
    a.extend(SHORT);
    let mut child = spawn(&a);
    // Once the new output has the name, the old one's 19,000 files are being removed.
    wait_for("the exchange", || !out.join("figures/f0.svg").exists());
    assert!(
        Command::new("kill")
            .args(["-TERM", &child.id().to_string()])
            .status()
            .unwrap()
            .success()
    );
    let code = child.wait().unwrap().code();
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    if code == Some(0) {
        // The removal ended before the signal came: nothing to say (a fast disk).
        return;
    }
    assert_eq!(code, Some(143), "{err}");
    assert!(
        err.contains("while removing the previous output") && err.contains("complete"),
        "{err}"
    );
    assert!(out.join("summary.json").is_file() && out.join(".quadctl-output").is_file());
    assert!(
        names(&d).iter().any(|n| n.contains("quadctl-partial")),
        "{:?}",
        names(&d)
    );
    let o = quadctl(&[
        "run",
        "xian2015",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.5",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && err.contains("removing `"), "{err}");
    assert_eq!(staging(&d), Vec::<String>::new());
}
