//! Values that were accepted and then rounded, ignored or left unbounded: each refused before
//! anything runs, naming its key.

use super::habits::{ok, p, refused, tmp};

#[test]
fn a_horizon_between_two_steps_is_refused_with_the_nearest_whole_ones() {
    let d = tmp("whole-steps");
    let out = d.join("o");
    // 1.5 steps of 1e-4 s: it used to run 2 steps (0.2 ms) without a word.
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            p(&out),
            "--set",
            "sim.t_final_s=0.00015",
        ],
        &[
            "`sim.t_final_s`",
            "is 1.5 steps of sim.step_s = 0.0001 s",
            "(e.g. 0.0001 or 0.0002)",
        ],
        &[],
    );
    // 33333.3 steps of 3e-4 s: the suggestions are whole step counts, printed short.
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            p(&out),
            "--set",
            "sim.step_s=3e-4",
            "--set",
            "sim.t_final_s=10",
        ],
        &["is 33333.3 steps", "(e.g. 9.9999 or 10.0002)"],
        &["3333.3333"],
    );
    ok(&[
        "run",
        "xian2015",
        "-o",
        p(&out),
        "-q",
        "--no-figures",
        "--set",
        "sim.step_s=3e-4",
        "--set",
        "sim.t_final_s=0.9999",
        "--set",
        "sim.record_rate_hz=1111.1111111111111",
        "--set",
        "sim.lowpass_hz=100",
        "--set",
        "metrics.steady_window_s=[0.5,0.9]",
    ]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_tune_bound_outside_its_keys_range_is_refused() {
    let d = tmp("tune-bounds");
    let short = [
        "--set",
        "sim.t_final_s=0.5",
        "--set",
        "metrics.steady_window_s=[0.25,0.5]",
    ];
    let mut args = vec!["tune", "xian2015", "--params", "controller.k2=-1:60"];
    args.extend(short);
    let out = d.join("o");
    args.extend(["-o", p(&out)]);
    // Every trial below 0 would have cost a guard: the search was silently cut in two.
    refused(
        &args,
        &[
            "--params",
            "controller.k2=-1:60",
            "the lower bound -1",
            "controller.k2",
        ],
        &["panicked"],
    );
    assert!(!out.exists());
    // The smallest subnormal start has no default bounds (x0/10 underflows to 0).
    let mut args = vec!["tune", "xian2015", "--params", "controller.k2"];
    args.extend(short);
    args.extend(["--set", "controller.k2=5e-324", "-o", p(&out)]);
    refused(&args, &["no finite, normal default bounds"], &[]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_campaigns_position_bound_on_an_attitude_base_and_its_series_in_flight_are_checked() {
    let d = tmp("campaign-checks");
    let c = d.join("c.toml");
    let write = |extra: &str| {
        std::fs::write(
            &c,
            format!(
                "name = \"t\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"sim.t_final_s=0.5\", \"metrics.steady_window_s=[0.25,0.5]\"]\n{extra}"
            ),
        )
        .unwrap()
    };
    let out = d.join("o");
    write("[outcome]\npos_rms_max_m = 0.01\n");
    refused(
        &["campaign", p(&c), "-o", p(&out)],
        &[
            "`outcome.pos_rms_max_m`",
            "applies to a position trajectory",
        ],
        &[],
    );
    assert!(!out.exists());
    // Each lane records its run's series until its metrics are computed: 2 threads × 4 lanes of
    // a 0.5 s run at 1 kHz (≈ 0.4 MB each) do not fit in 1 MB.
    write("");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["-j", "2", "campaign", p(&c), "-o", p(&out)])
        .env("QUADCTL_MAX_RECORD_MB", "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("`sim.t_final_s`") && err.contains("8 runs held at once"),
        "{err}"
    );
    assert!(!out.exists());
    ok(&["-q", "campaign", p(&c), "-o", p(&out)]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_vehicles_value_the_plant_refuses_is_said_to_come_with_the_vehicle() {
    let d = tmp("vehicle-values");
    let v = d.join("v.toml");
    let cf = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../presets/vehicles/crazyflie2.toml"),
    )
    .unwrap();
    // A vehicle file may say 1e7 kg (with rotors to lift it); the plant refuses it.
    let huge = cf
        .lines()
        .map(|l| match l.split(' ').next() {
            Some("mass_kg") => "mass_kg = 1e7".to_string(),
            Some("rotor_thrust_limits_n") => "rotor_thrust_limits_n = [0.0, 1e9]".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(huge, cf);
    std::fs::write(&v, huge).unwrap();
    refused(
        &["run", "xian2015", "-o", p(&d.join("o")), "--vehicle", p(&v)],
        &["onto vehicle `", "v.toml", "1000000 kg"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_bad_value_in_a_trajectory_table_names_its_key() {
    let d = tmp("trajectory-keys");
    let out = d.join("o");
    for (preset, set, key) in [
        (
            "waypoints",
            "reference.segment_times_s=[3,\"x\",3,3]",
            "`reference.segment_times_s[1]`",
        ),
        ("waypoints", "reference.ends=\"x\"", "`reference.ends`"),
        (
            "waypoints",
            "reference.waypoints[2].position_m=[0,0,\"a\"]",
            "`reference.waypoints[2]`",
        ),
        ("circle", "reference.radius_m=\"x\"", "`reference.radius_m`"),
        ("circle", "reference.radiu_m=1", "`reference.radiu_m`"),
    ] {
        // It used to say only "at `reference`".
        refused(&["run", preset, "-o", p(&out), "--set", set], &[key], &[]);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn tune_refuses_overlapping_and_whole_number_parameters() {
    let d = tmp("tune-params");
    let out = d.join("o");
    for (params, needles) in [
        // k1[0] was reported tuned, and tuned.toml held k1 = [m, m, m] (its value overwritten).
        (
            "controller.k1[0]=0.1:10,controller.k1",
            &["`controller.k1` and `controller.k1[0]` overlap"][..],
        ),
        (
            "controller.k1,controller.k1[2]=0.1:10",
            &["`controller.k1[2]` and `controller.k1` overlap"],
        ),
        // It failed at the start point on "invalid type: floating point `0`, expected u64".
        (
            "seed=0:100",
            &["`seed` takes whole numbers", "quadctl sweep"],
        ),
    ] {
        refused(
            &[
                "tune",
                "xian2015",
                "--params",
                params,
                "--set",
                "sim.t_final_s=0.5",
                "--set",
                "metrics.steady_window_s=[0.25,0.5]",
                "-o",
                p(&out),
            ],
            needles,
            &[],
        );
    }
    // An integer written for a real gain is tuned as a real.
    ok(&[
        "-q",
        "tune",
        "xian2015",
        "--params",
        "controller.k2=2:60",
        "--set",
        "controller.k2=7",
        "--set",
        "sim.t_final_s=0.5",
        "--set",
        "metrics.steady_window_s=[0.25,0.5]",
        "--max-iters",
        "1",
        "-o",
        p(&out),
    ]);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_campaign_whose_runs_end_before_the_steady_window_is_refused() {
    let d = tmp("campaign-window");
    let c = d.join("c.toml");
    // Every run was `not_tracked` ("tracked 0.0 %") without a word.
    std::fs::write(
        &c,
        "name = \"s\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"sim.t_final_s=2\"]\n",
    )
    .unwrap();
    let out = d.join("o");
    refused(
        &["campaign", p(&c), "-o", p(&out)],
        &[
            "`metrics.steady_window_s` = [10.0, 20.0]",
            "starts after the runs end",
        ],
        &["started"],
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn messages_name_the_element_the_flag_and_the_file() {
    let d = tmp("messages");
    let out = d.join("o");
    let out = p(&out);
    // Each used to blame something else, or nothing precise.
    refused(
        &["compare", "xian2015", "--controllers", ",", "-o", out],
        &["name 1 is empty"],
        &["listed twice"],
    );
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            out,
            "--set",
            "controller.nn_update_gain[5]=-1",
        ],
        &["`controller.nn_update_gain[5]`"],
        &[],
    );
    refused(
        &["campaign", "robustness-paper", "--runs", "0", "-o", out],
        &["bad --runs `0`: must be at least 1"],
        &["invalid scenario"],
    );
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            out,
            "--set",
            "sim.record_rate_hz=1e-3",
        ],
        &["`sim.lowpass_hz`", "(= 0.001 Hz)"],
        &[],
    );
    let cf = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../presets/vehicles/crazyflie2.toml"),
    )
    .unwrap();
    let v = d.join("nomass.toml");
    std::fs::write(
        &v,
        cf.lines()
            .filter(|l| !l.starts_with("mass_kg"))
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .unwrap();
    refused(
        &["run", "xian2015", "-o", out, "--vehicle", p(&v)],
        &["at `vehicle`: missing field `mass_kg`"],
        &["vehicle.."],
    );
    refused(
        &[
            "sweep",
            "xian2015",
            "--param",
            "controller.kind=\"pd-fullstate\",\"geometric-so3\"",
            "-o",
            out,
        ],
        &["sweeping controller.kind keeps the other [controller] keys"],
        &[],
    );
    // A --set the vehicle replaces is said so first (it was refused for the 2 kg it replaces).
    refused(
        &[
            "run",
            "xian2015-realistic",
            "-o",
            out,
            "--vehicle",
            "crazyflie2",
            "--set",
            "actuators.thrust_limits_n=[0,0.1]",
        ],
        &["is replaced by the vehicle `crazyflie2`"],
        &["must lie inside"],
    );
    // A tiny guard in exponent form (it printed 300 digits).
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            out,
            "--set",
            "controller.guard_tilt_min=1e-300",
            "--set",
            "initial.q=[0.7071067811865476,0.7071067811865476,0,0]",
        ],
        &["below guard 1e-300 (67)"],
        &["0000000000"],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn references_beyond_the_plant_steps_reach_and_overlapping_draws_are_refused() {
    let d = tmp("second-review");
    let out = d.join("o");
    let o = p(&out);
    for (set, needle) in [
        // Flown aliased (z_d held at 2 m), or with ż_d of −1.2e300, exit 0.
        (
            "reference.altitude.omega_r_s=5e-5",
            "`reference.altitude.omega_r_s`",
        ),
        (
            "reference.altitude.rise_time_s=1e-300",
            "`reference.altitude.rise_time_s`",
        ),
        // f·t + φ rounded to φ: ω_d constant.
        (
            "reference.attitude.phase_rad=[1e20,1e20,1e20]",
            "`reference.attitude.phase_rad[0]`",
        ),
        (
            "disturbance.force_z_n.phase_rad=1e20",
            "`disturbance.force_z_n.phase_rad`",
        ),
        // Run 1's: flown aliased; a fall blamed on the tilt guard; [1,1,0,0] flown as a 90° turn.
        (
            "reference.attitude.freq_rad_s=1e5",
            "`reference.attitude.freq_rad_s`",
        ),
        (
            "actuators.thrust_limits_n=[0,0.16]",
            "the weight m·g = 19.62 N",
        ),
        ("initial.q=[1,1,0,0]", "has norm 1.41421 (not 1)"),
    ] {
        refused(&["run", "xian2015", "-o", o, "--set", set], &[needle], &[]);
    }
    // CSV times of another clock (Unix seconds): it hovered at the first row, exit 0.
    let csv = d.join("epoch.csv");
    let mut rows = String::from("t,x,y,z,yaw\n");
    for i in 0..20 {
        rows.push_str(&format!(
            "{},{},0,1,0\n",
            1.7e9 + f64::from(i),
            0.2 * f64::from(i)
        ));
    }
    std::fs::write(&csv, rows).unwrap();
    let set = format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv));
    refused(
        &[
            "run",
            "step",
            "-o",
            o,
            "--set",
            &set,
            "--set",
            "sim.t_final_s=5",
        ],
        &["`reference.path`", "outside the run (0 … 5 s)"],
        &[],
    );
    // A per-element draw of an array and a draw of one of its elements: one was overwritten.
    let c = d.join("c.toml");
    std::fs::write(
        &c,
        "name = \"o\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"sim.t_final_s=2\", \"metrics.steady_window_s=[1,2]\"]\n\
         [[param]]\nkey = \"plant.inertia_kg_m2\"\ndist = { kind = \"uniform\", low = 0.7, high = 1.3 }\nrelative = true\nper_element = true\n\
         [[param]]\nkey = \"plant.inertia_kg_m2[0]\"\ndist = { kind = \"uniform\", low = 1.0, high = 1.5 }\n",
    )
    .unwrap();
    refused(
        &["campaign", p(&c), "-o", o],
        &["`param[1].key`", "param[0] draws `plant.inertia_kg_m2`"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_campaign_keeps_its_precision_with_a_word_and_a_late_signal_is_reported() {
    let d = tmp("precision-signal");
    let c = d.join("c.toml");
    let write = |t: &str, w: &str| {
        std::fs::write(
            &c,
            format!(
                "name = \"p\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"controller.mode=\\\"sampled\\\"\", \"controller.rate_hz=1000\", \"sim.step_s=1e-3\", \"sim.record_rate_hz=100\", \"sim.lowpass_hz=5\", \"sim.t_final_s={t}\", \"metrics.steady_window_s={w}\"]\n"
            ),
        )
        .unwrap()
    };
    write("2", "[1,2]");
    let out = d.join("o");
    ok(&["-q", "campaign", p(&c), "-o", p(&out), "--precision", "f32"]);
    // Run again without --precision: the f32 rows are kept, and it says so (it was silent).
    let again = ok(&["-q", "campaign", p(&c), "-o", p(&out)]);
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(
        err.contains("was flown in f32") && err.contains("`--force`"),
        "{err}"
    );
    // A signal after every run has started: the outputs are complete, and the status says
    // the signal (it was 0).
    write("600", "[300,600]");
    let late = d.join("late");
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["-q", "campaign", p(&c), "-o", p(&late)])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let t = std::time::Instant::now();
    while !late.join("runlog.csv").exists() {
        assert!(t.elapsed().as_secs() < 60, "the campaign did not start");
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    std::thread::sleep(std::time::Duration::from_millis(50));
    let k = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(143));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(late.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["runs_done"], 4, "{s}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_relative_draw_of_zero_is_refused_and_a_full_stderr_does_not_stop_a_campaign() {
    let d = tmp("zero-draw");
    let c = d.join("c.toml");
    let body = "name = \"z\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\nset = [\"sim.t_final_s=2\", \"metrics.steady_window_s=[1,2]\"]\n";
    std::fs::write(
        &c,
        format!("{body}[[param]]\nkey = \"initial.zdot_m_s\"\ndist = {{ kind = \"uniform\", low = 0.5, high = 2 }}\nrelative = true\n"),
    )
    .unwrap();
    // Every row drew 0.0 (ż(0) = 0 in the base).
    let out = d.join("o");
    refused(
        &["campaign", p(&c), "-o", p(&out)],
        &["`initial.zdot_m_s` = 0.0: a relative draw multiplies the base value"],
        &[],
    );
    // Its notes cannot be written: the campaign still flies and writes its outputs (it ended
    // at its first note).
    std::fs::write(&c, body).unwrap();
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["campaign", p(&c), "-o", p(&out)])
        .stderr(full)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0));
    assert!(out.join("runs.csv").is_file());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn third_review_a_drawn_tuned_key_json_as_written_and_a_blind_law_are_refused() {
    let d = tmp("third-review");
    let c = d.join("tk.toml");
    std::fs::write(
        &c,
        "name = \"tk\"\nseed = 1\nruns = 4\nbase = \"xian2015\"\n[[param]]\nkey = \"controller.k2\"\ndist = { kind = \"uniform\", low = 10, high = 30 }\n",
    )
    .unwrap();
    let short = [
        "--set",
        "sim.t_final_s=1",
        "--set",
        "metrics.steady_window_s=[0.5,1]",
    ];
    let out = d.join("o");
    // It "converged" at its start in 0 iterations: the draw replaced the trial value.
    let mut a = vec![
        "tune",
        "xian2015",
        "--params",
        "controller.k2=5:40",
        "--campaign",
        p(&c),
    ];
    a.extend(short);
    a.extend(["-o", p(&out)]);
    refused(
        &a,
        &[
            "bad --params `controller.k2`",
            "draws `controller.k2` (its param[0].key)",
        ],
        &[],
    );
    // --json prints summary.json as written (a parse and print rounded 1.9260000000000002).
    let r = d.join("r");
    let mut a = vec![
        "run",
        "xian2015",
        "-o",
        p(&r),
        "-q",
        "--no-figures",
        "--json",
    ];
    a.extend(short);
    let o = ok(&a);
    let file = std::fs::read_to_string(r.join("summary.json")).unwrap();
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim_end(),
        file.trim_end()
    );
    for args in [&["man", "--json"][..], &["completions", "bash", "--json"]] {
        refused(args, &["--json:", "not JSON"], &[]);
    }
    // One sample in the whole run: the law flew blind on it (exit 0).
    refused(
        &[
            "run",
            "xian2015-realistic",
            "-o",
            p(&out),
            "--set",
            "sensors.rate_hz=1e-9",
        ],
        &["`sensors.rate_hz`", "samples once (at t = 0)"],
        &[],
    );
    std::fs::remove_dir_all(&d).unwrap();
}
