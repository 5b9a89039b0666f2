//! Inputs that were accepted without a word or refused under the wrong name: each now refused
//! (or noted) naming what was given.

use super::habits::{ok, p, refused, tmp};

const SHORT_SET: [&str; 8] = [
    "--set",
    "sim.t_final_s=1",
    "--set",
    "metrics.steady_window_s=[0.5,1]",
    "--set",
    "metrics.settle_after_s=0.5",
    "--set",
    "sim.lowpass_hz=2",
];

#[test]
fn a_vehicle_or_campaign_file_that_does_not_parse_is_named_as_such() {
    let d = tmp("wording-parse");
    let v = d.join("v.toml");
    std::fs::write(&v, "[vehicle]\nmass_kg = \"x\"\n").unwrap();
    refused(
        &["run", "xian2015", "-o", p(&d.join("o")), "--vehicle", p(&v)],
        &["cannot parse vehicle: at `vehicle.mass_kg`"],
        &["cannot parse scenario"],
    );
    std::fs::write(&v, "[vehicle]\nname = \"v\"\n[extra]\n").unwrap();
    refused(
        &["run", "xian2015", "-o", p(&d.join("o")), "--vehicle", p(&v)],
        &["cannot parse vehicle: at `extra`"],
        &["cannot parse scenario"],
    );
    let c = d.join("c.toml");
    std::fs::write(&c, "base = \"xian2015\"\nrunz = 3\n").unwrap();
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["cannot parse campaign: at `runz`: unknown field `runz`"],
        &["cannot parse scenario"],
    );
    // A missing field of the file itself has no path to name (it was "at `.`").
    std::fs::write(&c, "base = \"xian2015\"\nruns = 3\n").unwrap();
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["cannot parse campaign: missing field `name`"],
        &["at `.`"],
    );
    std::fs::write(
        &c,
        "name = \"c\"\nseed = 1\nruns = 3\nbase = \"nowhere.toml\"\n",
    )
    .unwrap();
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["cannot parse campaign: at `base`: cannot read"],
        &["cannot parse scenario"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_constant_normal_and_a_mixed_choice_are_refused_or_recorded_as_one_kind() {
    let d = tmp("wording-dists");
    let c = d.join("c.toml");
    let write = |dist: &str| {
        std::fs::write(
            &c,
            format!(
                "name = \"c\"\nseed = 1\nruns = 6\nbase = \"xian2015\"\nset = [\"sim.t_final_s=1\", \"metrics.steady_window_s=[0.5,1]\", \"metrics.settle_after_s=0.5\", \"sim.lowpass_hz=2\"]\n[[param]]\nkey = \"plant.mass_kg\"\ndist = {dist}\n"
            ),
        )
        .unwrap()
    };
    // A std of 0 draws the mean every time (a uniform with low = high was already refused).
    write("{ kind = \"normal\", mean = 2.0, std = 0.0 }");
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["`param[0].dist.std` = 0.0", "a std of 0 draws the mean"],
        &[],
    );
    // A bad mean is named as the mean (it was blamed on the std).
    write("{ kind = \"normal\", mean = nan, std = 1.0 }");
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["`param[0].dist.mean`"],
        &["dist.std"],
    );
    // Numbers and a word: every row records the index (the word's row read as a 1 kg draw).
    write("{ kind = \"choice\", values = [3.0, \"x\", 2.5] }");
    let out = d.join("o");
    let _ = super::habits::quadctl(&["-q", "campaign", p(&c), "-o", p(&out)]);
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let mut rows = csv.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = head
        .iter()
        .position(|h| *h == "param.plant.mass_kg")
        .unwrap();
    let seen: std::collections::BTreeSet<String> = rows
        .map(|r| r.split(',').nth(col).unwrap().to_string())
        .collect();
    assert!(!seen.is_empty());
    for v in &seen {
        let x: f64 = v.parse().unwrap();
        assert!([0.0, 1.0, 2.0].contains(&x), "recorded {x}: {seen:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn tune_and_sweep_lists_refuse_empty_and_repeated_items() {
    let d = tmp("wording-lists");
    let out = d.join("o");
    let tune = |params: &str, objective: &str| -> Vec<String> {
        let mut a: Vec<String> = [
            "tune",
            "xian2015",
            "-o",
            p(&out),
            "--params",
            params,
            "--objective",
            objective,
            "--max-iters",
            "1",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(SHORT_SET.iter().map(|s| s.to_string()));
        a
    };
    let args = tune("controller.k2,", "");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(&args, &["--params", "an empty parameter"], &[]);
    let args = tune("controller.k2", "att=1,att=2");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(&args, &["the term `att` is weighted twice"], &["rms"]);
    // The unknown term is named, not its weight.
    let args = tune("controller.k2", "speed=-1");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        &args,
        &["unknown objective term `speed`"],
        &["finite number"],
    );
    fn sweep<'a>(param: &'a str, out: &'a str) -> Vec<&'a str> {
        let mut a = vec!["sweep", "xian2015", "-o", out, "--param", param];
        a.extend(SHORT_SET);
        a
    }
    refused(
        &sweep("controller.k2=10,10", p(&out)),
        &["the value `10` is given twice"],
        &[],
    );
    refused(
        &sweep("controller.k2=10,20,1e1", p(&out)),
        &["the value `1e1` is given twice (as `10`)"],
        &[],
    );
    refused(
        &[
            &sweep("controller.k2=10,20", p(&out))[..],
            &["--metrics", "failure"],
        ]
        .concat(),
        &["metric `failure` is text, not a number"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_finished_campaign_resumed_with_another_engine_says_it_changes_nothing() {
    let d = tmp("wording-engine");
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "name = \"c\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"sim.t_final_s=1\", \"metrics.steady_window_s=[0.5,1]\", \"metrics.settle_after_s=0.5\", \"sim.lowpass_hz=2\"]\n",
    )
    .unwrap();
    let out = d.join("o");
    ok(&["-q", "campaign", p(&c), "-o", p(&out)]);
    let again = ok(&["campaign", "--resume", p(&out), "--engine", "scalar"]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("is already flown (the batch engine): --engine changes nothing"),
        "{err}"
    );
    let s = std::fs::read_to_string(out.join("summary.json")).unwrap();
    assert!(s.contains("\"engine\": \"batch\""), "{s}");
    // The f32 warning of a resume does not offer `--force`, which --resume does not take alone.
    let f = d.join("f");
    ok(&["-q", "campaign", p(&c), "-o", p(&f), "--precision", "f32"]);
    std::fs::remove_file(f.join("summary.json")).unwrap();
    let again = ok(&["-q", "campaign", "--resume", p(&f)]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("was flown in f32") && err.contains("the campaign with `--out` and `--force`"),
        "{err}"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn compare_heads_its_single_case_as_the_scenario_given() {
    let d = tmp("wording-compare");
    let out = d.join("o");
    let mut a = vec![
        "compare",
        "step",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--controllers",
        "xian2015-ofb",
    ];
    a.extend(["--set", "sim.t_final_s=1"]);
    ok(&a);
    let md = std::fs::read_to_string(out.join("compare.md")).unwrap();
    assert!(
        md.contains("## Case `paper` (the scenario as given)"),
        "{md}"
    );
    assert!(!md.contains("## Scenario `paper`"), "{md}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A campaign whose base flies rotor limits (thrust clipped at 0), at three low-pass cut-offs:
/// the same flights are the same outcomes (a low-pass ringing below 0 made runs
/// `infeasible_thrust`: 5, 4 and 3 tracked of 40 for 1, 2 and 5 Hz).
#[test]
fn a_campaigns_outcomes_do_not_move_with_the_lowpass() {
    let d = tmp("wording-lowpass");
    let c = d.join("c.toml");
    let mut seen = Vec::new();
    for hz in ["1", "2", "5"] {
        std::fs::write(
            &c,
            format!(
                "name = \"mid\"\nseed = 11\nruns = 24\nbase = \"xian2015-realistic\"\nset = [\"sim.t_final_s=3\", \"metrics.steady_window_s=[2,3]\", \"metrics.settle_after_s=1.5\", \"sim.lowpass_hz={hz}\", \"sim.record_rate_hz=1000\"]\n[[param]]\nkey = \"plant.mass_kg\"\ndist = {{ kind = \"normal\", mean = 1.0, std = 0.1 }}\nrelative = true\n[[param]]\nkey = \"controller.k2\"\ndist = {{ kind = \"choice\", values = [10.0, 20.0, 40.0] }}\n[attitude]\nkind = \"within-angle\"\nmax_angle_deg = 60.0\n[outcome]\nev_rms_max = 0.05\nez_rms_max_m = 0.2\n"
            ),
        )
        .unwrap();
        let out = d.join(format!("o{hz}"));
        ok(&["-q", "campaign", p(&c), "-o", p(&out)]);
        let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
        let outcomes: Vec<String> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(1).unwrap().to_string())
            .collect();
        seen.push(outcomes);
    }
    assert!(
        !seen[0].iter().any(|o| o == "infeasible_thrust"),
        "{seen:?}"
    );
    assert_eq!(seen[0], seen[1]);
    assert_eq!(seen[0], seen[2]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// Refusals and words the fourth review asked for: each was accepted without one.
#[test]
fn fourth_review_refusals_name_what_was_given() {
    let d = tmp("wording-fourth");
    let out = d.join("o");
    let run = |extra: &[&str]| {
        let mut a = vec!["run", "xian2015", "-o", p(&out), "-q", "--no-figures"];
        a.extend(&SHORT_SET[..2]);
        a.extend(&SHORT_SET[4..]);
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    // A preset name that is also a file here is not chosen silently.
    let dir = d.join("cwd");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("step"), "name = \"mine\"\n").unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .current_dir(&dir)
        .args(["run", "step", "-o", "o", "-q", "--no-figures"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("`step` is a scenario preset and also a file here: give `./step`"),
        "{err}"
    );
    // An --out inside a file.
    std::fs::write(d.join("afile"), "x").unwrap();
    refused(
        &["run", "xian2015", "-o", p(&d.join("afile").join("sub"))],
        &["which is a file, not a directory"],
        &["File exists"],
    );
    // A sweep --set inside the swept key was ignored at every point.
    let mut a = vec![
        "sweep",
        "xian2015",
        "-o",
        p(&out),
        "--param",
        "controller.k1=[1,1,1],[2,2,2]",
        "--set",
        "controller.k1[0]=5",
    ];
    a.extend(SHORT_SET);
    refused(
        &a,
        &["`controller.k1[0]` lies inside `controller.k1`, the swept key"],
        &[],
    );
    let mut a = vec![
        "sweep",
        "xian2015",
        "-o",
        p(&out),
        "--param",
        "controller.k2=1,2",
        "--metrics",
    ];
    for (m, needle) in [
        (",", "name 1 is empty"),
        (
            "rotor_range_n[1],rotor_range_n",
            "`rotor_range_n[1]` is listed twice",
        ),
        ("completed", "a column of every table already"),
    ] {
        let mut b = a.clone();
        b.push(m);
        b.extend(SHORT_SET);
        refused(&b, &[needle], &[]);
    }
    a.truncate(0);
    // A campaign `set` twice, and a `set` an absolute draw replaces.
    let c = d.join("c.toml");
    for (extra, needle) in [
        (
            "set = [\"controller.k2=3\", \"controller.k2=30\"]\n",
            "set[0] sets `controller.k2` already",
        ),
        (
            "set = [\"plant.mass_kg=3\"]\n[[param]]\nkey = \"plant.mass_kg\"\ndist = { kind = \"uniform\", low = 1.0, high = 2.0 }\n",
            "the campaign's set `plant.mass_kg=3` is replaced by this draw",
        ),
    ] {
        std::fs::write(
            &c,
            format!("name = \"c\"\nseed = 1\nruns = 3\nbase = \"xian2015\"\n{extra}"),
        )
        .unwrap();
        refused(&["campaign", p(&c), "-o", p(&out)], &[needle], &[]);
    }
    // tune --campaign with a vehicle tuned the paper's 2 kg vehicle.
    std::fs::write(
        &c,
        "name = \"c\"\nseed = 1\nruns = 2\nbase = \"xian2015\"\nvehicle = \"crazyflie2\"\n",
    )
    .unwrap();
    let mut t = vec![
        "tune",
        "xian2015",
        "-o",
        p(&out),
        "--params",
        "controller.k2",
        "--max-iters",
        "1",
        "--campaign",
        p(&c),
    ];
    t.extend(SHORT_SET);
    refused(
        &t,
        &[
            "flies the vehicle `crazyflie2`",
            "give --vehicle crazyflie2",
        ],
        &[],
    );
    // A window the run covers in part is said to be cut.
    let args = run(&["--set", "metrics.steady_window_s=[0.5,50]"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ok(&args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("the steady window [0.5, 50] s ends after the run (1 s): its metrics are over [0.5, 1] s"),
        "{err}"
    );
    // A warning that cannot be written fails the command (the CHANGELOG's promise).
    let args = run(&["--set", "metrics.steady_window_s=[0.5,50]"]);
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(&args)
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A reference that stops before the run ends gets a note; a named pipe as a trajectory is
/// refused at once (its open waited forever); a resumed shard's summary line names its runs.
#[test]
fn a_reference_that_ends_early_is_noted_and_a_pipe_is_no_input() {
    let d = tmp("wording-ends");
    let out = d.join("o");
    let o = ok(&[
        "run",
        "step",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "reference.start_s=100",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(
            "note: the step starts at reference.start_s = 100 s, at or after the run's end (20 s)"
        ),
        "{err}"
    );
    let csv = d.join("t.csv");
    std::fs::write(&csv, "t,x,y,z,yaw\n0,0,0,1,0\n1.4,0,0,1.5,0\n").unwrap();
    let o = ok(&[
        "run",
        "step",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        &format!("reference={{ kind = \"csv\", path = \"{}\" }}", p(&csv)),
        "--set",
        "sim.t_final_s=4",
        "--set",
        "metrics.steady_window_s=[2,4]",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("ends at 1.4 s, before the run's end (4 s)"),
        "{err}"
    );
    let fifo = d.join("fifo");
    assert!(
        std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .unwrap()
            .success()
    );
    let t = std::time::Instant::now();
    refused(
        &[
            "run",
            "step",
            "-o",
            p(&out),
            "--set",
            &format!("reference={{ kind = \"csv\", path = \"{}\" }}", p(&fifo)),
        ],
        &["named pipe"],
        &[],
    );
    assert!(t.elapsed().as_secs() < 10);
    std::fs::remove_dir_all(&d).unwrap();
}
