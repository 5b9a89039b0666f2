//! Nothing wrong: a metric means what its name and docs say, a flag is applied or refused, and
//! an input is read within a bound.

use super::habits::{ok, p, paper_campaign, tmp};

/// The first time after which `ok` holds at every later row of the recorded series.
fn settle_in_csv(csv: &str, col: &str, ok: impl Fn(f64) -> bool) -> Option<f64> {
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (it, ic) = (
        head.iter().position(|h| *h == "t").unwrap(),
        head.iter().position(|h| *h == col).unwrap(),
    );
    let mut since = None;
    for l in lines {
        let f: Vec<f64> = l
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        match (ok(f[ic]), since) {
            (true, None) => since = Some(f[it]),
            (false, _) => since = None,
            _ => {}
        }
    }
    since
}

#[test]
fn a_run_settling_at_e0_minus_one_has_settled() {
    let d = tmp("e0sign");
    let out = d.join("neg");
    // Started in the other hemisphere (e0 = −0.985, 20°): the law settles at e0 = −1, the
    // same attitude as +1.
    ok(&[
        "run",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--set",
        "initial.q=[-0.9848078, -0.1736482, 0.0, 0.0]",
    ]);
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let last = csv.lines().last().unwrap();
    assert!(last.split(',').nth(9).unwrap().parse::<f64>().unwrap() < -0.999);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let record_dt = 1e-3 * 1.000_001; // the preset records at 1 kHz
    for (key, level) in [("t_settle_e0_0p99_s", 0.99), ("t_settle_e0_0p999_s", 0.999)] {
        let got = s[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} is {}", s[key]));
        // Independently, from the recorded column (the metric reads every step).
        let want = settle_in_csv(&csv, "e0", |e| e.abs() >= level).unwrap();
        assert!(
            (got - want).abs() <= record_dt,
            "{key}: {got} s, the recorded e0 says {want} s"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn sweep_flies_the_vehicle_it_is_given_and_reproduce_refuses_one() {
    let d = tmp("sweepvehicle");
    let short = ["--set", "sim.t_final_s=2", "-q", "--vehicle", "crazyflie2"];
    let sw = d.join("sw");
    let mut a = vec![
        "sweep",
        "xian2015",
        "--param",
        "controller.k2=10,20",
        "-o",
        p(&sw),
        "--metrics",
        "t_settle_ev_inf_1em2_s,rotor_range_n",
    ];
    a.extend(short);
    ok(&a);
    let csv = std::fs::read_to_string(sw.join("sweep.csv")).unwrap();
    let row = csv.lines().nth(2).unwrap();
    // The point k2 = 20 is `run` with the same --set and --vehicle, and not the paper's vehicle.
    for (vehicle, same) in [(true, true), (false, false)] {
        let r = d.join(format!("r{vehicle}"));
        let mut a = vec![
            "run",
            "xian2015",
            "-o",
            p(&r),
            "--no-figures",
            "--set",
            "controller.k2=20",
        ];
        a.extend(if vehicle { &short[..] } else { &short[..3] });
        ok(&a);
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(r.join("summary.json")).unwrap())
                .unwrap();
        let t = s["t_settle_ev_inf_1em2_s"].as_f64().unwrap();
        let hi = s["rotor_range_n"][1].as_f64().unwrap();
        let cells: Vec<f64> = row
            .split(',')
            .map(|c| c.parse().unwrap_or(f64::NAN))
            .collect();
        // (summary.json prints times to the step's digits; sweep.csv in full)
        let matches = cells.iter().any(|c| (c - t).abs() < 1e-9) && cells.contains(&hi);
        assert_eq!(matches, same, "vehicle {vehicle}: {row} against {t}, {hi}");
    }
    super::habits::refused(
        &[
            "reproduce",
            "-o",
            p(&d.join("rep")),
            "--vehicle",
            "crazyflie2",
        ],
        &["--vehicle", "paper's vehicle"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn inputs_are_read_within_a_bound() {
    let d = tmp("bounded");
    let t = std::time::Instant::now();
    // A device: read no further than the bound (it used to fill memory).
    super::habits::refused(
        &["check", "/dev/zero"],
        &["/dev/zero", "holds more than 4.0 MB"],
        &[],
    );
    super::habits::refused(
        &[
            "run",
            "waypoints",
            "-o",
            p(&d.join("o")),
            "--set",
            "reference={kind=\"csv\",path=\"/dev/zero\"}",
        ],
        &["reference.path", "holds more than 32.0 MB"],
        &[],
    );
    // A scenario file over the bound is refused from its size, before it is parsed.
    let big = d.join("big.toml");
    std::fs::write(&big, format!("# {}\n", "x".repeat(5_000_000))).unwrap();
    super::habits::refused(&["check", p(&big)], &["5.0 MB", "at most 4.0 MB"], &[]);
    // A CSV of one long line of NULs: the message quotes 60 characters of it, not 1 MB.
    let nul = d.join("nul.csv");
    std::fs::write(&nul, vec![0u8; 1_000_000]).unwrap();
    let err = super::habits::refused(
        &[
            "run",
            "waypoints",
            "-o",
            p(&d.join("o")),
            "--set",
            &format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&nul)),
        ],
        &["header must be", "more characters"],
        &[],
    );
    assert!(err.len() < 1000, "{} bytes of message", err.len());
    assert!(t.elapsed() < std::time::Duration::from_secs(10));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn values_that_would_be_ignored_are_refused() {
    use super::habits::refused;
    let d = tmp("ignored");
    refused(
        &["check", "xian2015", "--set", "controller.k2=7\nfoo=1"],
        &["another assignment (`foo`)"],
        &[],
    );
    refused(
        &["check", "xian2015", "--set", "controller.k2=1e309"],
        &["`1e309` is beyond the range of a 64-bit float"],
        &["invalid type"],
    );
    refused(&["-j", "0", "presets"], &["--threads 0"], &[]);
    let tune = |extra: &[&str]| {
        let mut a = vec![
            "tune",
            "xian2015",
            "--params",
            "controller.k2=1:50",
            "-o",
            "unused-tune-out",
        ];
        a.extend(extra);
        a.into_iter().map(str::to_owned).collect::<Vec<_>>()
    };
    let t = tune(&["--tol", "nan"]);
    refused(
        &t.iter().map(String::as_str).collect::<Vec<_>>(),
        &["--tol NaN"],
        &[],
    );
    let t = tune(&["--objective", "rms=0,effort=0,saturation=0,guard=0"]);
    refused(
        &t.iter().map(String::as_str).collect::<Vec<_>>(),
        &["--objective", "every weight is 0"],
        &[],
    );
    let head = "name = \"x\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\n";
    let param =
        "[[param]]\nkey = \"plant.mass_kg\"\ndist = { kind = \"uniform\", low = 1, high = 2 }\n";
    for (body, needle) in [
        (
            format!("{head}[outcome]\nev_rms_max = -1\n"),
            "outcome.ev_rms_max",
        ),
        (
            format!("{head}[outcome]\nez_rms_max_m = nan\n"),
            "outcome.ez_rms_max_m",
        ),
        (format!("{head}{param}{param}"), "param[1].key"),
    ] {
        let c = d.join("c.toml");
        std::fs::write(&c, body).unwrap();
        refused(&["campaign", p(&c), "-o", p(&d.join("o"))], &[needle], &[]);
        assert!(!d.join("o").exists(), "{needle}: the output was created");
    }
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["run", "xian2015", "-o", p(&d.join("r")), "-q"])
        .env("QUADCTL_MAX_RECORD_MB", "abc")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    // Named as the environment variable it is, not as a scenario key.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("bad QUADCTL_MAX_RECORD_MB (environment variable) `abc`")
            && !err.contains("invalid scenario"),
        "{err}"
    );
    assert!(!std::path::Path::new("unused-tune-out").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn statistics_say_how_many_runs_they_cover_and_ranges_keep_both_ends() {
    let d = tmp("counts");
    let c = d.join("c");
    paper_campaign(30, &c);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    // runs.csv read as CSV (a failure's text holds commas, quoted).
    let mut r = csv::Reader::from_path(c.join("runs.csv")).unwrap();
    let head: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    let total = s["statistics_runs"].as_u64().unwrap();
    assert_eq!(total, 30);
    let counts = s["quantile_runs"].as_object().unwrap();
    assert!(counts.len() >= 5, "{counts:?}");
    for (m, n) in counts {
        let (used, out) = (n[0].as_u64().unwrap(), n[1].as_u64().unwrap());
        assert_eq!(used + out, total, "{m}");
        // Independently: the rows of runs.csv with a finite value of a scalar metric.
        if let Some(i) = head.iter().position(|h| h == m) {
            let finite = rows
                .iter()
                .filter(|r| r[i].parse::<f64>().is_ok_and(f64::is_finite))
                .count() as u64;
            assert_eq!(used, finite, "{m}");
        }
    }
    let md = std::fs::read_to_string(c.join("campaign.md")).unwrap();
    assert!(md.contains("| runs | left out |") && md.contains("(max of 3 elements)"));
    // A sweep of a range metric shows its two ends.
    let sw = d.join("sw");
    ok(&[
        "-q",
        "sweep",
        "xian2015",
        "--param",
        "controller.k2=10,20",
        "-o",
        p(&sw),
        "--set",
        "sim.t_final_s=2",
        "--metrics",
        "rotor_range_n",
    ]);
    let csv = std::fs::read_to_string(sw.join("sweep.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with("rotor_range_n[0],rotor_range_n[1]"),
        "{csv}"
    );
    let lo: f64 = csv
        .lines()
        .nth(1)
        .unwrap()
        .split(',')
        .nth(3)
        .unwrap()
        .parse()
        .unwrap();
    assert!(lo < 0.0, "the lower end of the rotor range: {lo}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn flags_that_would_be_ignored_or_blamed_on_another_are_named() {
    use super::habits::refused;
    let d = tmp("flags");
    let c = d.join("c");
    paper_campaign(4, &c);
    refused(
        &["campaign", "--resume", p(&c), "--shard", "1/2"],
        &["leave out --shard 1/2"],
        &[],
    );
    refused(
        &[
            "tune",
            "xian2015",
            "--params",
            "controller.k2=1:50",
            "--draws",
            "0",
            "-o",
            p(&d.join("t")),
        ],
        &["--draws"],
        &["`runs`"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// Values the engine cannot integrate are refused before the run with their key (they validated
/// and then stopped the run at its first step, exit 2, naming nothing); extreme numbers in
/// messages are printed in exponent form (1e-300 was 300 digits).
#[test]
fn values_the_engine_cannot_integrate_are_refused_with_their_key() {
    use super::habits::{quadctl, refused};
    for (set, needles) in [
        (
            "plant.mass_kg=1e-300",
            &["`plant.kz_n_s_per_m`", "plant.mass_kg = 1e-300", "RK4"][..],
        ),
        (
            "plant.inertia_kg_m2=[1.25,1.25,1e-300]",
            &["`plant.damping_g[4]`", "plant.inertia_kg_m2[2] = 1e-300"],
        ),
        (
            "plant.damping_g=[0.065,1e308,0.065,0.065,0.065,0.065]",
            &["`plant.damping_g[1]`", "at 1 rad/s"],
        ),
        ("plant.kz_n_s_per_m=1e308", &["`plant.kz_n_s_per_m`"]),
        (
            "plant.gravity_m_s2=1e308",
            &["`plant.gravity_m_s2`", "overflow"],
        ),
        ("initial.z_m=1e308", &["`initial.z_m`", "divergence bound"]),
        ("initial.xy_m=[0,-2e6]", &["`initial.xy_m[1]`", "1e6 m"]),
        ("initial.zdot_m_s=1e308", &["`initial.zdot_m_s`", "1e4 m/s"]),
        (
            "initial.omega_rad_s=[0,0,1e308]",
            &["`initial.omega_rad_s[2]`"],
        ),
        (
            "reference.attitude.amplitude_rad_s=[1e308,0.3,0.3]",
            &["`reference.attitude.amplitude_rad_s[0]`"],
        ),
        (
            "reference.altitude.a1_m=1e308",
            &["`reference.altitude.a1_m`"],
        ),
        ("sim.t_final_s=1e-300", &["sim.t_final_s = 1e-300"]),
    ] {
        let err = refused(
            &["check", "xian2015", "--set", set],
            needles,
            &["run stopped"],
        );
        assert!(
            !err.contains(&"0".repeat(40)) && !err.contains(&"9".repeat(40)),
            "{set}: {err}"
        );
    }
    // The values of a warning too.
    let d = tmp("extreme");
    for set in [
        "sim.lowpass_hz=1e-300",
        "metrics.steady_window_s=[10,1e308]",
    ] {
        let o = quadctl(&[
            "run",
            "xian2015",
            "-q",
            "--no-figures",
            "--set",
            "sim.t_final_s=0.5",
            "--set",
            set,
            "-o",
            p(&d.join("o")),
            "--force",
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{set}: {err}");
        assert!(err.contains("not computed"), "{set}: {err}");
        assert!(!err.contains(&"0".repeat(40)), "{set}: {err}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A latency longer than the run is refused; a tuned parameter that ends on a bound of its range
/// is named (the optimum may lie beyond it).
#[test]
fn a_latency_longer_than_the_run_and_a_tune_ending_on_a_bound_are_named() {
    use super::habits::{quadctl, refused};
    refused(
        &[
            "check",
            "xian2015-realistic",
            "--set",
            "sensors.latency_ticks=100000",
        ],
        &[
            "`sensors.latency_ticks`",
            "10000 controller ticks",
            "never receive",
        ],
        &[],
    );
    ok(&[
        "check",
        "xian2015-realistic",
        "--set",
        "sensors.latency_ticks=9999",
    ]);
    let d = tmp("bound");
    let tune = |range: &str| {
        let o = quadctl(&[
            "tune",
            "xian2015",
            "--params",
            &format!("controller.k2={range}"),
            "--set",
            "sim.t_final_s=3",
            "--set",
            "metrics.steady_window_s=[2,3]",
            "--set",
            "metrics.settle_after_s=2",
            "--max-iters",
            "20",
            "-q",
            "--force",
            "-o",
            p(&d.join("t")),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let err = tune("1:25");
    assert!(
        err.contains("`controller.k2` ended at its upper bound 25 (")
            && err.contains("widen its range"),
        "{err}"
    );
    // Inside a wide range it ends away from the bounds, without the warning.
    let err = tune("1:1000");
    assert!(!err.contains("ended at its"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// Natural spline ends with too few waypoints, and a path beyond the divergence bound, are named
/// as such (both said "the minimum-snap system is singular").
#[test]
fn a_spline_that_cannot_be_built_says_why() {
    use super::habits::refused;
    let wp = |n: usize| {
        let pts = ["[0,0,1]", "[2,0,1.5]", "[2,2,1]", "[0,2,1.5]", "[0,0,1]"];
        format!(
            "reference={{kind=\"min-snap\",ends=\"natural\",segment_times_s=[{}],waypoints=[{}]}}",
            vec!["3.0"; n - 1].join(","),
            pts[..n]
                .iter()
                .map(|p| format!("{{position_m={p},yaw_rad=0}}"))
                .collect::<Vec<_>>()
                .join(",")
        )
    };
    for n in [2, 3] {
        refused(
            &["check", "waypoints", "--set", &wp(n)],
            &[
                "`reference.ends`",
                "natural ends need at least 4 waypoints (3 segments)",
                "rest",
            ],
            &["singular"],
        );
    }
    let d = tmp("natural-ends");
    let out = d.join("o");
    ok(&[
        "run",
        "waypoints",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--set",
        &wp(4),
        "--set",
        "sim.t_final_s=0.5",
        "--set",
        "metrics.steady_window_s=[0.25,0.5]",
    ]);
    std::fs::remove_dir_all(&d).unwrap();
    // `check` evaluates the paper's references, which a trajectory has not (it printed the
    // disturbance's bounds alone, "holds").
    refused(
        &["check", "waypoints", "--set", &wp(4)],
        &["`reference.kind` = \"min-snap\"", "fly it (`quadctl run`)"],
        &[],
    );
    refused(
        &[
            "check",
            "waypoints",
            "--set",
            "reference={kind=\"min-snap\",segment_times_s=[3],waypoints=[{position_m=[0,0,1],yaw_rad=0},{position_m=[1e308,0,1],yaw_rad=0}]}",
        ],
        &["`reference.waypoints[1].position_m[0]`", "divergence bound"],
        &["singular"],
    );
    let d = tmp("spline");
    let csv = d.join("far.csv");
    std::fs::write(&csv, "t,x,y,z,yaw\n0,0,0,1,0\n1,1e308,0,1,0\n2,0,0,1,0\n").unwrap();
    refused(
        &[
            "check",
            "waypoints",
            "--set",
            &format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv)),
        ],
        &["line 3", "`x` is beyond 1e6 m"],
        &["singular"],
    );
    std::fs::write(&csv, "t,x,y,z,yaw\n0,0,0,1,0\n1,1,0,1,0\n2,0,0,1,0\n").unwrap();
    refused(
        &[
            "check",
            "waypoints",
            "--set",
            &format!(
                "reference={{kind=\"csv\",path=\"{}\",ends=\"natural\"}}",
                p(&csv)
            ),
        ],
        &["natural ends need at least 4 rows", "the file has 3"],
        &["singular"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A vehicle whose rotor speed limits cannot hold its weight is named under the key it gives.
#[test]
fn rotor_speed_limits_that_cannot_hold_the_weight_are_named_as_given() {
    use super::habits::refused;
    let d = tmp("speeds");
    let text = String::from_utf8(ok(&["show", "vehicle:hummingbird"]).stdout).unwrap();
    let file = d.join("slow.toml");
    std::fs::write(
        &file,
        text.replace(
            "rotor_speed_limits_rad_s = [0.0, 1500.0]",
            "rotor_speed_limits_rad_s = [0.0, 400.0]",
        ),
    )
    .unwrap();
    refused(
        &["check", "xian2015", "--vehicle", p(&file)],
        &[
            "`vehicle.rotor_speed_limits_rad_s` = [0.0, 400.0]",
            "k_f ω²",
            "must lie inside",
        ],
        &["rotor_thrust_limits_n"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A yaw no heading can be read from (1e308 rad: it used to fly, exit 0, its heading rounding)
/// and a yaw rate beyond the engine's rate bound are refused before the run, named; a yaw of
/// many turns is flown.
#[test]
fn a_trajectory_yaw_beyond_its_bounds_is_refused_by_name() {
    use super::habits::refused;
    refused(
        &["check", "figure8", "--set", "reference.yaw_rad=1e308"],
        &["`reference`", "a yaw of 1.000e308 rad", "beyond 1e6 rad"],
        &["0000000000"],
    );
    refused(
        &["check", "step", "--set", "reference.to_yaw_rad=1e5"],
        &["`reference`", "a yaw rate of", "beyond 1e4 rad/s"],
        &[],
    );
    let d0 = tmp("yaw-turns");
    ok(&[
        "run",
        "step",
        "-o",
        p(&d0.join("o")),
        "-q",
        "--no-figures",
        "--set",
        "reference.to_yaw_rad=100",
        "--set",
        "sim.t_final_s=0.5",
        "--set",
        "metrics.steady_window_s=[0.25,0.5]",
    ]);
    std::fs::remove_dir_all(&d0).unwrap();
    let d = tmp("yaw");
    let csv = d.join("yaw.csv");
    std::fs::write(&csv, "t,x,y,z,yaw\n0,0,0,1,0\n1,1,0,1,-1e308\n2,0,0,1,0\n").unwrap();
    refused(
        &[
            "check",
            "waypoints",
            "--set",
            &format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv)),
        ],
        &["line 3", "`yaw` is beyond 1e6 rad"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A quaternion quantum of 1 or more (no measurement: it flew as if 0), a name of megabytes or
/// with control characters, and a TOML error on a line of megabytes: refused in a few lines.
#[test]
fn meaningless_quanta_long_names_and_long_lines_are_refused_briefly() {
    use super::habits::refused;
    refused(
        &[
            "check",
            "xian2015-realistic",
            "--set",
            "sensors.attitude_quantum=2",
        ],
        &["`sensors.attitude_quantum`", "must be below 1"],
        &[],
    );
    ok(&[
        "check",
        "xian2015-realistic",
        "--set",
        "sensors.attitude_quantum=0.5",
    ]);
    let d = tmp("long");
    let text = String::from_utf8(ok(&["show", "xian2015"]).stdout).unwrap();
    let named = |name: &str| {
        let mut v: toml::Table = toml::from_str(&text).unwrap();
        v.insert("name".into(), toml::Value::String(name.into()));
        let f = d.join("named.toml");
        std::fs::write(&f, toml::to_string(&v).unwrap()).unwrap();
        f
    };
    for name in ["N".repeat(100_000), "\u{1b}[31mRED\u{1b}[0m".to_string()] {
        let f = named(&name);
        let err = refused(&["check", p(&f)], &["`name`", "control characters"], &[]);
        assert!(err.len() < 2000 && !err.contains('\u{1b}'), "{err:?}");
    }
    let long = d.join("long.toml");
    std::fs::write(
        &long,
        format!("{text}\nextra = \"{}\" x\n", "A".repeat(3_000_000)),
    )
    .unwrap();
    let err = refused(&["check", p(&long)], &["TOML parse error"], &[]);
    assert!(err.len() < 5000, "{} bytes of message", err.len());
    std::fs::remove_dir_all(&d).unwrap();
}

/// `compare --set` of a gain of the scenario's law is refused when no compared controller flies
/// that law's gains (each flies its documented ones: the value was ignored); the keys every law
/// shares, and a contender that keeps the gains, still take it.
#[test]
fn compare_refuses_a_gain_no_contender_flies() {
    use super::habits::{ok, refused};
    let d = tmp("reach");
    let out = d.join("c");
    let run = |controllers: &str, set: &[&str]| {
        let mut a = vec![
            "compare",
            "xian2015",
            "--controllers",
            controllers,
            "--no-figures",
            "-q",
        ];
        a.extend(["--set", "sim.t_final_s=0.5", "-o", p(&out)]);
        for s in set {
            a.extend(["--set", s]);
        }
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    fn args(v: &[String]) -> Vec<&str> {
        v.iter().map(String::as_str).collect()
    }
    let a = run("pd-fullstate,geometric-so3", &["controller.k2=99"]);
    refused(
        &args(&a),
        &[
            "`controller.k2` sets a gain of the scenario's law `xian2015-ofb`",
            "pd-fullstate, geometric-so3",
        ],
        &[],
    );
    assert!(!out.exists());
    let k2 = |set: &[&str]| {
        ok(&args(&run("xian2015-ofb-nonn,pd-fullstate", set)));
        std::fs::read_to_string(out.join("compare.csv")).unwrap()
    };
    assert_ne!(
        k2(&["controller.k2=99"]),
        k2(&[]),
        "the ablation flies the scenario's k2"
    );
    ok(&args(&run(
        "pd-fullstate",
        &["controller.mode=\"sampled\"", "controller.rate_hz=500"],
    )));
}

/// `compare` and `sweep` check the memory of the series they hold at once, as `run` does (they
/// grew past 1.8 GB on sim.t_final_s = 1e5); a `--set` of the swept key is refused (it was
/// dropped at every point).
#[test]
fn compare_and_sweep_bound_their_memory_and_refuse_a_set_of_the_swept_key() {
    use super::habits::refused;
    let d = tmp("held");
    let t = std::time::Instant::now();
    refused(
        &[
            "compare",
            "xian2015",
            "--controllers",
            "pd-fullstate",
            "--no-figures",
            "--set",
            "sim.t_final_s=1e5",
            "-o",
            p(&d.join("c")),
        ],
        &["`sim.t_final_s`", "held at once", "QUADCTL_MAX_RECORD_MB"],
        &[],
    );
    refused(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.k2=10,20",
            "--set",
            "sim.t_final_s=1e5",
            "-o",
            p(&d.join("s")),
        ],
        &["`sim.t_final_s`", "held at once"],
        &[],
    );
    assert!(
        t.elapsed() < std::time::Duration::from_secs(5),
        "{:?}",
        t.elapsed()
    );
    refused(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.k2=10,40",
            "--set",
            "controller.k2=5",
            "-o",
            p(&d.join("s")),
        ],
        &["`controller.k2` is the swept key"],
        &[],
    );
    assert!(!d.join("c").exists() && !d.join("s").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// A campaign none of whose runs could start says so instead of printing "NaN %".
#[test]
fn a_campaign_where_no_run_flew_prints_no_nan_rate() {
    let d = tmp("none-flew");
    let out = d.join("c");
    // Run 0 of robustness-paper draws an attitude its law refuses before t = 0.
    let o = ok(&["campaign", "robustness-paper", "--runs", "1", "-o", p(&out)]);
    let said = String::from_utf8_lossy(&o.stderr).to_string() + &String::from_utf8_lossy(&o.stdout);
    let md = std::fs::read_to_string(out.join("campaign.md")).unwrap();
    assert!(!said.contains("NaN") && !md.contains("NaN"), "{said}\n{md}");
    assert!(
        said.contains("n/a (no runs)") && md.contains("no run flew"),
        "{said}\n{md}"
    );
    // Statistics over no run at all (a merge of the last shard alone: the prefix is empty).
    let s2 = d.join("s2");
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
    let m = d.join("m");
    ok(&[
        "-q",
        "campaign",
        "merge",
        p(&s2),
        "--allow-missing",
        "-o",
        p(&m),
    ]);
    let md = std::fs::read_to_string(m.join("campaign.md")).unwrap();
    let html = std::fs::read_to_string(m.join("campaign.html")).unwrap();
    assert!(!md.contains("NaN") && !html.contains("NaN"), "{md}");
    assert!(md.contains("success rate n/a (no runs)"), "{md}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A controller rate that gives the run no tick names the rate (it blamed
/// `sensors.latency_ticks`, never set); a campaign draw of initial.q beside `[attitude]`, which
/// writes over it (the draw was recorded and never flown), is refused.
#[test]
fn a_rate_without_ticks_and_an_overwritten_draw_are_named() {
    use super::habits::refused;
    refused(
        &[
            "check",
            "xian2015-realistic",
            "--set",
            "controller.rate_hz=1e-300",
        ],
        &["`controller.rate_hz`", "no controller tick"],
        &["latency"],
    );
    let d = tmp("q-draw");
    let text = String::from_utf8(ok(&["show", "robustness-paper"]).stdout).unwrap();
    let mut v: toml::Table = toml::from_str(&text).unwrap();
    assert!(v.contains_key("attitude"));
    let params = v.get_mut("param").unwrap().as_array_mut().unwrap();
    params[0]
        .as_table_mut()
        .unwrap()
        .insert("key".into(), toml::Value::String("initial.q[1]".into()));
    let f = d.join("q.toml");
    std::fs::write(&f, toml::to_string(&v).unwrap()).unwrap();
    refused(
        &["campaign", p(&f), "--runs", "2", "-o", p(&d.join("o"))],
        &["`param[0].key`", "`[attitude]` sets initial.q"],
        &[],
    );
    assert!(!d.join("o").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// `check`'s table prints extreme numbers in exponent form (1e300 printed 301 digits).
#[test]
fn the_check_table_prints_extreme_numbers_briefly() {
    let o = super::habits::quadctl(&["check", "xian2015", "--set", "controller.k1z_n=1e300"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("(82)") && !out.contains(&"0".repeat(30)),
        "{out}"
    );
}

/// An integer beyond TOML's range is named as such (it read "invalid type: string").
#[test]
fn an_integer_beyond_toml_is_named() {
    super::habits::refused(
        &["check", "xian2015", "--set", "seed=18446744073709551615"],
        &["`18446744073709551615` is beyond the range of an integer"],
        &["invalid type"],
    );
}

/// `tune --campaign` over a campaign that draws attitudes its law rejects (run 0 of
/// robustness-paper) tunes, each rejected draw costing `guard = 2` as `tune --help` says (one
/// such draw aborted the whole tune); `--draws`, `--max-iters` beyond their caps, settings of
/// draws without draws and a doubled objective term are refused.
#[test]
fn tune_over_a_campaign_with_rejected_draws_tunes_and_its_flags_are_bounded() {
    use super::habits::refused;
    let d = tmp("tune-campaign");
    let out = d.join("t");
    let base = [
        "tune",
        "xian2015",
        "--set",
        "sim.t_final_s=0.3",
        "--set",
        "metrics.steady_window_s=[0.1,0.3]",
        "--params",
        "controller.k2=1:60",
        "--max-iters",
        "2",
        "-o",
        p(&out),
    ];
    fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        [base, extra].concat()
    }
    ok(&with(
        &base,
        &["--campaign", "robustness-paper", "--draws", "4"],
    ));
    let s = std::fs::read_to_string(out.join("tune.json")).unwrap();
    assert!(s.contains("\"guard\""), "{s}");
    for (extra, said) in [
        (
            &["--draws", "100000000"][..],
            "--draws 100000000: at most 10000",
        ),
        (&["--stat", "p95"][..], "--stat applies to the draws"),
        (&["--spread", "0.9"][..], "--spread applies"),
        (
            &["--objective", "att=1,att=2"][..],
            "`att` is weighted twice",
        ),
        (
            &["--objective", "rms=1,pos=2"][..],
            "`pos` is weighted twice",
        ),
    ] {
        refused(&with(&base, extra), &[said], &[]);
    }
    let mut many = base.to_vec();
    many[9] = "1000000";
    refused(&many, &["--max-iters 1000000: at most 100000"], &[]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// A campaign none of whose draws is a valid scenario is refused before it starts (it flew
/// nothing and exited 0); a random V̄ range past 1e6 is named (≥ 9e307 panicked).
#[test]
fn a_campaign_of_only_invalid_draws_and_a_huge_vbar_range_are_refused() {
    use super::habits::refused;
    let d = tmp("invalid-draws");
    for (key, dist) in [
        ("seed", "{kind=\"uniform\",low=0.5,high=2}"),
        (
            "controller.vbar.range",
            "{kind=\"uniform\",low=2e6,high=1.7e308}",
        ),
    ] {
        let c = d.join("c.toml");
        std::fs::write(
            &c,
            format!(
                "name=\"x\"\nseed=7\nruns=8\nbase=\"xian2015\"\nset=[\"controller.vbar={{kind=\\\"random\\\",range=1.0}}\",\"sim.t_final_s=0.2\"]\n[[param]]\nkey=\"{key}\"\ndist={dist}\n"
            ),
        )
        .unwrap();
        let out = d.join("out");
        refused(
            &["campaign", p(&c), "-o", p(&out)],
            &["none of these 8 draws is a valid scenario", key],
            &["started"],
        );
        assert!(!out.exists());
    }
    for cmd in [
        &["run", "xian2015", "-o"][..],
        &["compare", "xian2015", "-o"],
    ] {
        let mut a = cmd.to_vec();
        let out = d.join("o");
        a.extend([
            p(&out),
            "--set",
            "controller.vbar={kind=\"random\",range=1e308}",
        ]);
        refused(
            &a,
            &["`controller.vbar.range` = 1e308", "(0, 1e6]"],
            &["panicked"],
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// A campaign's figure captions name the steady window by its key, not as "10–20 s" whatever
/// the window was.
#[test]
fn campaign_captions_do_not_hardcode_the_steady_window() {
    let d = tmp("captions");
    let out = d.join("c");
    ok(&[
        "-q",
        "campaign",
        "robustness-paper",
        "--runs",
        "4",
        "-o",
        p(&out),
    ]);
    for f in ["campaign.md", "campaign.html"] {
        let text = std::fs::read_to_string(out.join(f)).unwrap();
        assert!(!text.contains("10–20 s"), "{f}");
        assert!(text.contains("RMS ‖e_v‖ (metrics.steady_window_s)"), "{f}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// Values that validated and then stopped the run at t = 0 with exit 2 naming nothing are
/// refused before it with their key: sensor biases and quantum, the position loop's command
/// filter and mass estimate, the paper law's mass estimate, CSV rows 1e-300 s apart.
#[test]
fn values_the_engine_cannot_fly_are_named_before_the_run() {
    use super::habits::refused;
    let d = tmp("named-before");
    let out = d.join("o");
    let csv = d.join("tiny.csv");
    std::fs::write(
        &csv,
        "t,x,y,z,yaw\n0,0,0,1,0\n1e-300,0,0,1,0\n1,0,0,1,0\n2,0,0,1,0\n3,0,0,1,0\n",
    )
    .unwrap();
    let csv_ref = format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv));
    for (base, set, key) in [
        (
            "xian2015",
            "sensors.attitude_bias_deg=[1e308,0,0]",
            "`sensors.attitude_bias_deg[0]`",
        ),
        (
            "xian2015",
            "sensors.altitude_bias_m=1e308",
            "`sensors.altitude_bias_m`",
        ),
        (
            "xian2015",
            "sensors.altitude_quantum_m=4.9e-324",
            "`sensors.altitude_quantum_m`",
        ),
        (
            "xian2015",
            "controller.mass_estimate_kg=1e308",
            "`controller.mass_estimate_kg` = 1e308",
        ),
        (
            "figure8",
            "controller.position.command_filter_rad_s=1e308",
            "`controller.position.command_filter_rad_s`",
        ),
        (
            "figure8",
            "controller.position.command_filter_damping=1e308",
            "`controller.position.command_filter_damping`",
        ),
        (
            "figure8",
            "controller.position.mass_estimate_kg=1e308",
            "`controller.position.mass_estimate_kg`",
        ),
        ("figure8", csv_ref.as_str(), "line 3"),
    ] {
        refused(
            &[
                "run",
                base,
                "-o",
                p(&out),
                "--set",
                set,
                "--set",
                "sim.t_final_s=0.2",
            ],
            &[key],
            &["= inf", "non-finite"],
        );
    }
    // The defaults still fly (the command filter's 20 rad/s, ζ = 1, at 1 ms).
    super::habits::ok(&[
        "-q",
        "run",
        "figure8",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.2",
    ]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// resolved.toml writes a float of 1e-300 or 1e300 in exponent form (it was 301 digits), and
/// the file flies the same run.
#[test]
fn resolved_toml_writes_extreme_floats_in_exponent_form() {
    let d = tmp("compact");
    let (a, b) = (d.join("a"), d.join("b"));
    let set = [
        "--set",
        "plant.kz_n_s_per_m=1e-300",
        "--set",
        "controller.eps1=1e-200",
    ];
    let mut args = vec![
        "-q",
        "run",
        "xian2015",
        "-o",
        p(&a),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.3",
    ];
    args.extend(set);
    ok(&args);
    let text = std::fs::read_to_string(a.join("resolved.toml")).unwrap();
    assert!(
        text.contains("kz_n_s_per_m = 1e-300") && text.contains("eps1 = 1e-200"),
        "{text}"
    );
    assert!(
        text.lines().all(|l| l.len() < 200),
        "a line of more than 200 characters"
    );
    ok(&[
        "-q",
        "run",
        p(&a.join("resolved.toml")),
        "-o",
        p(&b),
        "--no-figures",
    ]);
    let series = |d: &std::path::Path| std::fs::read(d.join("timeseries.csv")).unwrap();
    assert_eq!(series(&a), series(&b));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A `--set` of a key `--vehicle` replaces is refused (it was dropped); a vehicle giving its
/// yaw coefficient twice, differently, is refused (k_m/k_f was ignored); a resume with nothing
/// left to fly keeps the engine that flew the runs, and a precision refusal names precisions.
#[test]
fn vehicle_keys_yaw_coefficients_and_resumed_engines_are_honest() {
    use super::habits::refused;
    let d = tmp("vehicle-honest");
    let out = d.join("o");
    for set in ["plant.mass_kg=3", "plant.inertia_kg_m2[0]=3"] {
        refused(
            &[
                "run",
                "xian2015",
                "-o",
                p(&out),
                "--set",
                set,
                "--vehicle",
                "crazyflie2",
            ],
            &[
                "is replaced by the vehicle `crazyflie2`",
                "would change nothing",
            ],
            &[],
        );
    }
    let v = d.join("v.toml");
    let cf = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../presets/vehicles/crazyflie2.toml"),
    )
    .unwrap();
    std::fs::write(
        &v,
        format!("{cf}\nthrust_coeff_n_per_rad2_s2 = 2e-8\nmoment_coeff_nm_per_rad2_s2 = 1e-9\n"),
    )
    .unwrap();
    refused(
        &["run", "xian2015", "-o", p(&out), "--vehicle", p(&v)],
        &["`vehicle.yaw_coeff_m`", "give the yaw coefficient once"],
        &[],
    );
    let c = d.join("c");
    ok(&[
        "-q",
        "campaign",
        "robustness-paper",
        "--runs",
        "4",
        "-o",
        p(&c),
    ]);
    ok(&["-q", "campaign", "--resume", p(&c), "--engine", "scalar"]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(c.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["engine"], "batch");
    refused(
        &["campaign", "--resume", p(&c), "--precision", "f32"],
        &["was run in f64 (the batch engine): resuming in f32"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// `check` bounds its work: a horizon of more than 10⁴ s is refused at once, naming the key (it
/// sampled 1e7 s every 1 ms, about an hour, with no progress).
#[test]
fn check_bounds_its_horizon() {
    use super::habits::refused;
    let t = std::time::Instant::now();
    refused(
        &[
            "check",
            "xian2015",
            "--set",
            "sim.step_s=0.01",
            "--set",
            "sim.t_final_s=1e7",
            "--set",
            "sim.record_rate_hz=100",
            "--set",
            "sim.lowpass_hz=5",
        ],
        &["`sim.t_final_s`", "at most 10000000 samples"],
        &[],
    );
    assert!(
        t.elapsed() < std::time::Duration::from_secs(2),
        "{:?}",
        t.elapsed()
    );
}

/// A record within QUADCTL_MAX_RECORD_MB that the system refuses (here an address-space limit)
/// is a clear error, not an allocation abort (exit 134).
#[test]
fn a_record_the_system_refuses_is_an_error() {
    use super::habits::p;
    if std::process::Command::new("prlimit")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("no prlimit here: not checked");
        return;
    }
    let d = tmp("refused-record");
    let o = std::process::Command::new("prlimit")
        .args([
            "--as=1500000000",
            env!("CARGO_BIN_EXE_quadctl"),
            "run",
            "xian2015",
            "-o",
        ])
        .arg(p(&d.join("o")))
        .args(["--no-figures", "--set", "sim.t_final_s=2e4"])
        .env("QUADCTL_MAX_RECORD_MB", "18446744073709551615")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("which the system refuses"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A CSV trajectory's relative path in a scenario file is read beside the file (it was read
/// from the working directory: another file of the same name flew without a word), and
/// resolved.toml names it absolutely, so it flies the same run from anywhere.
#[test]
fn a_csv_path_is_read_beside_its_scenario_file() {
    use std::process::Command;
    let d = tmp("csv-beside");
    std::fs::create_dir_all(d.join("sub")).unwrap();
    let rows = |dx: f64| {
        (0..5).fold("t,x,y,z,yaw\n".to_string(), |s, i| {
            s + &format!("{i},{},0,1,0\n", dx * f64::from(i))
        })
    };
    std::fs::write(d.join("sub/good.csv"), rows(0.0)).unwrap();
    std::fs::write(d.join("good.csv"), rows(1.0)).unwrap();
    let base = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["show", "figure8"])
        .output()
        .unwrap();
    let text = String::from_utf8(base.stdout).unwrap();
    let (a, b) = (
        text.find("[reference]").unwrap(),
        text.find("[disturbance]").unwrap(),
    );
    let sc = format!(
        "{}[reference]\nkind = \"csv\"\npath = \"good.csv\"\n\n{}",
        &text[..a],
        &text[b..]
    );
    std::fs::write(d.join("sub/sc.toml"), sc).unwrap();
    let run = |cwd: &std::path::Path, scenario: &str, out: &str| {
        let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
            .args([
                "-q",
                "run",
                scenario,
                "-o",
                out,
                "--no-figures",
                "--set",
                "sim.t_final_s=4",
            ])
            .current_dir(cwd)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    run(&d, "sub/sc.toml", "r");
    let resolved = std::fs::read_to_string(d.join("r/resolved.toml")).unwrap();
    let want = std::fs::canonicalize(d.join("sub"))
        .unwrap()
        .join("good.csv");
    assert!(
        resolved.contains(&format!("path = \"{}\"", want.display())),
        "{resolved}"
    );
    let xd_max = |dir: &std::path::Path| {
        let t = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
        let mut lines = t.lines();
        let col = lines
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == "x_d")
            .unwrap();
        lines
            .map(|l| l.split(',').nth(col).unwrap().parse::<f64>().unwrap().abs())
            .fold(0.0, f64::max)
    };
    assert_eq!(
        xd_max(&d.join("r")),
        0.0,
        "flew the working directory's good.csv"
    );
    // A --set of another reference key keeps the file's path beside the file.
    let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args([
            "-q",
            "run",
            "sub/sc.toml",
            "-o",
            "r3",
            "--no-figures",
            "--set",
            "sim.t_final_s=4",
        ])
        .args(["--set", "reference.ends=\"rest\""])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        xd_max(&d.join("r3")),
        0.0,
        "reference.ends moved the path to the working directory"
    );
    let elsewhere = d.join("sub");
    run(&elsewhere, p(&d.join("r/resolved.toml")), p(&d.join("r2")));
    assert_eq!(
        std::fs::read(d.join("r/timeseries.csv")).unwrap(),
        std::fs::read(d.join("r2/timeseries.csv")).unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// Accepted without effect before, refused now with what is wrong: a controller or a metric
/// listed twice, a tuned run setting, man pages into another command's output, a plant of
/// 1e200 kg, a disturbance above the step's Nyquist rate.
#[test]
fn doubled_lists_run_settings_and_aliased_inputs_are_refused() {
    use super::habits::refused;
    let d = tmp("doubled");
    let o = d.join("o");
    refused(
        &[
            "compare",
            "xian2015",
            "--controllers",
            "pd-fullstate,pd-fullstate",
            "-o",
            p(&o),
        ],
        &["`pd-fullstate` is listed twice"],
        &[],
    );
    refused(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.k2=1,2",
            "--metrics",
            "time_saturated_s,time_saturated_s",
            "-o",
            p(&o),
        ],
        &["`time_saturated_s` is listed twice"],
        &[],
    );
    for key in ["sim.t_final_s", "metrics.settle_after_s"] {
        refused(
            &["tune", "xian2015", "--params", key, "-o", p(&o)],
            &["is a setting of the run"],
            &[],
        );
    }
    let c = d.join("c");
    paper_campaign(2, &c);
    refused(
        &["man", "-o", p(&c)],
        &["holds the output of `quadctl campaign`"],
        &[],
    );
    assert!(!c.join("quadctl.1").exists());
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            p(&o),
            "--set",
            "plant.mass_kg=1e200",
        ],
        &["`plant.mass_kg`"],
        &[],
    );
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            p(&o),
            "--set",
            "disturbance.force_z_n.freq_rad_s=1e5",
        ],
        &["`disturbance.force_z_n.freq_rad_s`", "Nyquist"],
        &[],
    );
    // A sensor faster than the plant step (it said "do not split into 18446744073709551615").
    refused(
        &[
            "run",
            "xian2015-realistic",
            "-o",
            p(&o),
            "--set",
            "sensors.rate_hz=1e308",
        ],
        &["`sensors.rate_hz`", "at most one per step"],
        &["18446744073709551615"],
    );
    assert!(!o.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

/// Messages that blamed the wrong thing: a resume of a folder that does not exist (it said
/// "give the same --out", which was given), the campaign presets (one was missing from the
/// list), a trajectory suite's `--set` that a preset refuses (no preset was named).
#[test]
fn resume_campaign_list_and_suite_messages_name_the_cause() {
    use super::habits::refused;
    let d = tmp("messages");
    let nope = d.join("nope");
    refused(
        &[
            "campaign",
            "robustness-paper",
            "--resume",
            p(&nope),
            "-o",
            p(&nope),
        ],
        &["no such directory, so nothing to resume"],
        &["give the same one"],
    );
    refused(&["campaign"], &["robustness-figure8"], &[]);
    refused(
        &[
            "compare",
            "--suite",
            "trajectories",
            "--set",
            "reference.radius_m=2",
            "-o",
            p(&d.join("o")),
        ],
        &["preset `hover-gust`", "radius_m"],
        &[],
    );
    // A base file that does not load is named; a campaign's vehicle file is said to belong in
    // the base scenario (it said "no such vehicle").
    std::fs::write(
        d.join("partial.toml"),
        "name = \"x\"\n[plant]\nmass_kg = 2\n",
    )
    .unwrap();
    let camp = |extra: &str| {
        let c = d.join("c.toml");
        std::fs::write(&c, format!("name = \"v\"\nseed = 1\nruns = 2\n{extra}")).unwrap();
        c
    };
    // A new controller.kind keeps the old law's gains: said (it blamed attitude_filter_init).
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            p(&d.join("o")),
            "--set",
            "controller.kind=\"pd-fullstate\"",
        ],
        &["`--set controller.kind` keeps the other [controller] keys"],
        &[],
    );
    let c = camp("base = \"partial.toml\"\n");
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["`base` = \"partial.toml\"", "does not load"],
        &[],
    );
    let c = camp("base = \"xian2015\"\nvehicle = \"v.toml\"\n");
    refused(
        &["campaign", p(&c), "-o", p(&d.join("o"))],
        &["no such built-in vehicle", "base scenario's [vehicle]"],
        &[],
    );
}
