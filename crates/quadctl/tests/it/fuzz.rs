//! A property test over the scenario's surface: every number of four presets (the paper's, the
//! realistic sampled one, a figure-8 and a min-snap course), set in turn to an extreme finite
//! value or NaN, is flown for 50 ms. Whatever the value, quadctl ends within a time and a
//! memory bound with exit 0, 1 (a message naming what is wrong) or 2 (a guard stopped the
//! run, which says so) — never a panic, a hang or a number printed with hundreds of digits —
//! and a value of the plant, the initial state, the reference or the step is refused before
//! the run (exit 1) rather than accepted and then stopped at the first step (exit 2). The same
//! over a vehicle file, a campaign file, every cell and shape of a CSV trajectory, `tune`'s
//! bounds and malformed `--set` paths.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use super::habits::{ok, p, tmp};

/// The numeric leaves of a TOML table: `(key, value)` for a number, `(key[i], array)` for an
/// element of an array of numbers (set whole, with that element replaced).
/// A numeric leaf: its key, and for an element of an array of numbers its index and the array.
type Leaf = (String, Option<(usize, Vec<f64>)>);

fn leaves(prefix: &str, v: &toml::Value, out: &mut Vec<Leaf>) {
    let num = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
    match v {
        toml::Value::Table(t) => {
            for (k, x) in t {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                leaves(&key, x, out);
            }
        }
        toml::Value::Array(a) if !a.is_empty() && a.iter().all(|x| num(x).is_some()) => {
            let vals: Vec<f64> = a.iter().map(|x| num(x).unwrap()).collect();
            for i in 0..a.len() {
                out.push((prefix.to_string(), Some((i, vals.clone()))));
            }
        }
        toml::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(&format!("{prefix}[{i}]"), x, out);
            }
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => out.push((prefix.to_string(), None)),
        _ => {}
    }
}

/// Exit code (None: killed), wall time, peak RSS (kB) and stderr of `quadctl args`, killed
/// after 30 s. The child is reaped by wait4(2) (for its rusage), not by `Child::wait`.
#[allow(clippy::zombie_processes)]
fn measured(args: &[&str]) -> (Option<i32>, Duration, i64, String) {
    let t = Instant::now();
    let mut child = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("quadctl starts");
    let pid = child.id() as libc::pid_t;
    // Read stderr while the child runs: a message longer than the pipe holds would block it.
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        use std::io::Read;
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let mut status = 0;
    // SAFETY: a zeroed rusage for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: our own child; WNOHANG polls, so that a hang is killed rather than waited on.
        let r = unsafe { libc::wait4(pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == pid {
            break;
        }
        assert!(r == 0, "wait4: {}", std::io::Error::last_os_error());
        if t.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let wall = t.elapsed();
    let err = reader.join().unwrap();
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, wall, usage.ru_maxrss, err)
}

/// What is wrong with an outcome of [`measured`], if anything: a panic, a hang, exit 1 without a
/// message naming the value, exit 2 without saying where the run stopped (or at all, for a
/// value that validation can refuse: `refusable`), a refusal over 2000 bytes, another exit
/// code, a number printed with every digit, more than 2 s or 512 MB.
fn judge(
    code: Option<i32>,
    wall: Duration,
    rss: i64,
    err: &str,
    refusable: bool,
) -> Option<String> {
    let why = match code {
        _ if err.contains("panicked") => Some("a panic"),
        None => Some("killed (a hang past 30 s)"),
        Some(1) if !(err.starts_with("error:") && err.contains('`')) => {
            Some("exit 1 without a message naming the value")
        }
        Some(1) if err.len() > 2000 => Some("a refusal longer than 2000 bytes"),
        Some(2) if !err.contains("run stopped at") => {
            Some("exit 2 without saying where the run stopped")
        }
        Some(2) if refusable => {
            Some("validated, then stopped by a guard (exit 1 naming the key expected)")
        }
        Some(0..=2) => None,
        Some(_) => Some("an exit code other than 0, 1, 2"),
    };
    why.map(String::from)
        .or_else(|| {
            (err.contains(&"0".repeat(40)) || err.contains(&"9".repeat(40)))
                .then(|| "a number printed with every digit".into())
        })
        .or_else(|| (wall > Duration::from_secs(2)).then(|| format!("{wall:?}")))
        .or_else(|| (rss > 512 * 1024).then(|| format!("peak RSS {rss} kB")))
}

/// `v` with the number at `key` (dotted, `[i]` for an element of an array of tables) replaced
/// by `x`; `idx` picks an element of an array of numbers.
fn set_leaf(v: &mut toml::Value, key: &str, idx: Option<usize>, x: f64) {
    let mut cur = v;
    for seg in key.split('.') {
        let (name, i) = match seg.split_once('[') {
            Some((n, rest)) => (
                n,
                Some(rest.trim_end_matches(']').parse::<usize>().unwrap()),
            ),
            None => (seg, None),
        };
        cur = cur.get_mut(name).unwrap();
        if let Some(i) = i {
            cur = cur.get_mut(i).unwrap();
        }
    }
    match idx {
        Some(i) => cur.as_array_mut().unwrap()[i] = toml::Value::Float(x),
        None => *cur = toml::Value::Float(x),
    }
}

const EXTREMES: [f64; 4] = [1e308, -1e308, 1e-300, f64::NAN];

#[test]
fn every_number_of_a_scenario_set_to_an_extreme_ends_in_a_clear_way() {
    let d = tmp("fuzz");
    let out = d.join("o");
    let (mut cases, mut worst_wall, mut worst_rss) = (0, Duration::ZERO, 0);
    let mut problems = Vec::new();
    for preset in ["xian2015", "xian2015-realistic", "figure8", "waypoints"] {
        let text = String::from_utf8(ok(&["show", preset]).stdout).unwrap();
        let table: toml::Value = toml::from_str(&text).unwrap();
        let mut keys = Vec::new();
        leaves("", &table, &mut keys);
        for (key, array) in keys {
            if key == "seed" {
                continue;
            }
            for x in EXTREMES {
                let value = if x.is_nan() {
                    "nan".to_string()
                } else {
                    format!("{x:e}")
                };
                let value = value.as_str();
                let set = match &array {
                    None => format!("{key}={value}"),
                    Some((i, vals)) => {
                        let elems: Vec<String> = vals
                            .iter()
                            .enumerate()
                            .map(|(k, x)| {
                                if k == *i {
                                    value.into()
                                } else {
                                    format!("{x:?}")
                                }
                            })
                            .collect();
                        format!("{key}=[{}]", elems.join(","))
                    }
                };
                let mut args = vec![
                    "run",
                    preset,
                    "-q",
                    "--no-figures",
                    "--force",
                    "-o",
                    p(&out),
                ];
                if key != "sim.t_final_s" {
                    args.extend(["--set", "sim.t_final_s=0.05"]);
                }
                args.extend(["--set", &set]);
                let (code, wall, rss, err) = measured(&args);
                cases += 1;
                worst_wall = worst_wall.max(wall);
                worst_rss = worst_rss.max(rss);
                let first_step = ["plant.", "initial.", "reference.", "sim."]
                    .iter()
                    .any(|k| key.starts_with(k))
                    && key != "sim.norm_drift_tol";
                let why = judge(code, wall, rss, &err, first_step);
                if let Some(why) = why {
                    problems.push(format!(
                        "{preset} --set {set}: {why} (exit {code:?}): {err}"
                    ));
                }
            }
        }
    }
    eprintln!(
        "{cases} cases: the slowest {worst_wall:?}, the largest peak RSS {} MB",
        worst_rss / 1024
    );
    assert!(cases > 1000, "{cases} cases");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The same over a vehicle file (`--vehicle FILE`) and a campaign file (two runs of it): every
/// number of `crazyflie2` and of `robustness-paper`.
#[test]
fn every_number_of_a_vehicle_or_a_campaign_set_to_an_extreme_ends_in_a_clear_way() {
    let d = tmp("fuzz-files");
    let (out, file) = (d.join("o"), d.join("f.toml"));
    let mut problems = Vec::new();
    let mut cases = 0;
    for (shown, args) in [
        (
            "vehicle:crazyflie2",
            vec![
                "run",
                "xian2015",
                "--set",
                "sim.t_final_s=0.05",
                "--vehicle",
                p(&file),
            ],
        ),
        (
            "robustness-paper",
            vec!["campaign", p(&file), "--runs", "2"],
        ),
    ] {
        let text = String::from_utf8(ok(&["show", shown]).stdout).unwrap();
        let table: toml::Value = toml::from_str(&text).unwrap();
        let mut keys = Vec::new();
        leaves("", &table, &mut keys);
        for (key, array) in keys {
            for x in EXTREMES {
                let mut v = table.clone();
                set_leaf(&mut v, &key, array.as_ref().map(|(i, _)| *i), x);
                if let Some(set) = v.get_mut("set").and_then(|s| s.as_array_mut()) {
                    // The campaign's runs cut short.
                    set.push(toml::Value::String("sim.t_final_s=0.5".into()));
                }
                std::fs::write(&file, toml::to_string(&v).unwrap()).unwrap();
                let mut a = args.clone();
                if key == "runs" {
                    a.truncate(2);
                }
                a.extend(["-q", "--no-figures", "--force", "-o", p(&out)]);
                if shown != "vehicle:crazyflie2" {
                    a.retain(|s| *s != "--no-figures");
                }
                let (code, wall, rss, err) = measured(&a);
                cases += 1;
                let refusable = shown.starts_with("vehicle:");
                if let Some(why) = judge(code, wall, rss, &err, refusable) {
                    problems.push(format!(
                        "{shown} {key}{array:?} = {x:e}: {why} (exit {code:?}): {err}"
                    ));
                }
            }
        }
    }
    assert!(cases > 100, "{cases} cases");
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Runs every case of `cases` (arguments, whether the input is bad and must be refused with
/// exit 1, or may be flown) and returns what went wrong.
fn judge_all(cases: &[(Vec<String>, bool)]) -> Vec<String> {
    let mut problems = Vec::new();
    for (args, bad) in cases {
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        let (code, wall, rss, err) = measured(&a);
        let why = judge(code, wall, rss, &err, true)
            .or_else(|| (*bad && code != Some(1)).then(|| "bad input not refused".into()));
        if let Some(why) = why {
            // The last line says what ended it (warnings before it are the run's).
            let last = err.lines().last().unwrap_or("");
            let shown: Vec<&str> = a.iter().copied().filter(|s| s.len() < 200).collect();
            problems.push(format!("{shown:?}: {why} (exit {code:?}): {last}"));
        }
    }
    problems
}

fn strings(a: &[&str]) -> Vec<String> {
    a.iter().map(|s| s.to_string()).collect()
}

/// Every cell of a five-row CSV trajectory set to an extreme or to text, and the file's shape
/// broken (a column missing or extra, rows out of order, a header only, a BOM, CRLF, blank
/// lines): each is refused naming the file's line or column (exit 1), or flown; never stopped
/// at the first step.
#[test]
fn every_cell_and_shape_of_a_csv_trajectory_ends_in_a_clear_way() {
    let d = tmp("fuzz-csv");
    let (out, csv) = (d.join("o"), d.join("t.csv"));
    let header = "t,x,y,z,yaw";
    let rows = [
        [0.0, 0.0, 0.0, 1.0, 0.0],
        [1.0, 0.5, 0.0, 1.0, 0.0],
        [2.0, 1.0, 0.5, 1.2, 0.1],
        [3.0, 0.5, 1.0, 1.0, 0.0],
        [4.0, 0.0, 0.0, 1.0, 0.0],
    ];
    let text = |rows: &[Vec<String>]| {
        let mut s = format!("{header}\n");
        for r in rows {
            s += &r.join(",");
            s.push('\n');
        }
        s
    };
    let base: Vec<Vec<String>> = rows
        .iter()
        .map(|r| r.iter().map(|x| format!("{x:?}")).collect())
        .collect();
    let mut files: Vec<(String, String, bool)> = Vec::new();
    for i in 0..rows.len() {
        for j in 0..5 {
            for v in ["1e308", "-1e308", "1e-300", "nan", "inf", "abc", ""] {
                let mut r = base.clone();
                r[i][j] = v.into();
                // A tiny value is a legitimate coordinate, and a legitimate first or second
                // time (later ones are out of order: refused).
                let bad = v != "1e-300" || (j == 0 && i > 1);
                files.push((format!("row {i} col {j} = {v:?}"), text(&r), bad));
            }
        }
    }
    let mut shapes: Vec<(&str, String, bool)> = vec![
        ("header only", format!("{header}\n"), true),
        ("empty", String::new(), true),
        (
            "no header",
            text(&base).split_once('\n').unwrap().1.into(),
            true,
        ),
        (
            "a column missing",
            text(&base.iter().map(|r| r[..4].to_vec()).collect::<Vec<_>>()),
            true,
        ),
        (
            "a column extra",
            text(
                &base
                    .iter()
                    .map(|r| [r.clone(), vec!["7".into()]].concat())
                    .collect::<Vec<_>>(),
            ),
            true,
        ),
        (
            "rows reversed",
            text(&base.iter().rev().cloned().collect::<Vec<_>>()),
            true,
        ),
        (
            "a row twice",
            text(&[base.clone(), vec![base[4].clone()]].concat()),
            true,
        ),
        ("a BOM", format!("\u{feff}{}", text(&base)), false),
        ("CRLF", text(&base).replace('\n', "\r\n"), false),
        ("blank lines", text(&base).replace('\n', "\n\n"), false),
        (
            "a quoted cell",
            text(&base).replacen("0.5", "\"0.5\"", 1),
            false,
        ),
        ("one row", text(&base[..1]), true),
    ];
    files.extend(shapes.drain(..).map(|(n, t, b)| (n.to_string(), t, b)));
    let mut problems = Vec::new();
    for (name, body, bad) in &files {
        std::fs::write(&csv, body).unwrap();
        let set = format!("reference={{kind=\"csv\",path=\"{}\"}}", p(&csv));
        let args = strings(&[
            "run",
            "waypoints",
            "-q",
            "--no-figures",
            "--force",
            "-o",
            p(&out),
            "--set",
            "sim.t_final_s=0.05",
            "--set",
            &set,
        ]);
        for pr in judge_all(&[(args, *bad)]) {
            problems.push(format!("{name}: {pr}"));
        }
    }
    assert!(files.len() > 180, "{} files", files.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// `tune`'s bounds at extremes, reversed, empty, malformed, and on keys that are not tunable:
/// each is refused naming the key (exit 1) or tuned (two iterations of a 50 ms run).
#[test]
fn every_tune_bound_ends_in_a_clear_way() {
    let d = tmp("fuzz-tune");
    let out = d.join("o");
    let mut cases = Vec::new();
    let bounds = [
        ("1e308:1e308", true),
        ("-1e308:1e308", true),
        ("1e-300:1e-299", false),
        ("nan:1", true),
        ("1:nan", true),
        ("inf:1", true),
        ("1:inf", true),
        ("5:5", true),
        ("60:1", true),
        (":", true),
        ("1:", true),
        (":1", true),
        ("abc:1", true),
        ("1:2:3", true),
        ("0:0", true),
        ("1:50", false),
    ];
    for key in ["controller.k2", "controller.k1[0]", "controller.eps1"] {
        for (b, bad) in bounds {
            cases.push((format!("{key}={b}"), bad));
        }
    }
    for (spec, bad) in [
        ("controller.nope=1:2", true),
        ("controller.k1=1:2", true),
        ("controller.k1[3]=1:2", true),
        ("controller.vbar=1:2", true),
        ("seed=1:2", true),
        ("", true),
        (",", true),
        ("controller.k2,controller.k2", true),
        ("=1:2", true),
    ] {
        cases.push((spec.to_string(), bad));
    }
    // Two iterations of a 50 ms run with `--params spec` and `extra`.
    let tune = |spec: &str, extra: &[&str]| {
        let mut a = strings(&["tune", "xian2015", "--params", spec, "--max-iters", "2"]);
        a.extend(strings(extra));
        a.extend(strings(&[
            "--set",
            "sim.t_final_s=0.05",
            "-q",
            "--force",
            "-o",
            p(&out),
        ]));
        a
    };
    let mut runs: Vec<(Vec<String>, bool)> = cases
        .iter()
        .map(|(spec, bad)| (tune(spec, &[]), *bad))
        .collect();
    // Default bounds [x0/10, 10·x0] around an extreme start.
    for x0 in ["1e308", "1e-300", "-1"] {
        let set = format!("controller.k2={x0}");
        runs.push((tune("controller.k2", &["--set", &set]), true));
    }
    let problems = judge_all(&runs);
    assert!(runs.len() > 50, "{} cases", runs.len());
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Malformed `--set` paths and values: each is refused naming what is wrong (exit 1).
#[test]
fn every_malformed_set_path_is_refused_by_name() {
    let d = tmp("fuzz-set");
    let out = d.join("o");
    let long = format!("controller.{}=1", "k".repeat(100_000));
    let deep = format!("{}=1", vec!["a"; 200].join("."));
    let sets = [
        "",
        "=",
        "=1",
        "controller",
        "controller.=1",
        ".k2=1",
        "controller..k2=1",
        "controller.k2.x=1",
        "controller.k1[3]=1",
        "controller.k1[99999999999999999999]=1",
        "controller.k1[-1]=1",
        "controller.k1[]=1",
        "controller.k1[0=1",
        "seed.x=1",
        "plant.damping_g[6]=1",
        "nosuchtable.x=1",
        "controller.k 2=1",
        "controller.ķ2=1",
        "disturbance.torque_nm[5].amplitude=1",
        "controller.k2==1",
        "controller.k2=[",
        "controller.k2={",
        "controller.k2=\"7\"",
        "controller.k2=",
        "controller=7",
        "plant=[]",
        "reference.kind=\"nope\"",
        "sim=1",
        long.as_str(),
        deep.as_str(),
    ];
    let runs: Vec<(Vec<String>, bool)> = sets
        .iter()
        .map(|s| {
            (
                strings(&[
                    "run",
                    "xian2015",
                    "-q",
                    "--no-figures",
                    "-o",
                    p(&out),
                    "--set",
                    s,
                ]),
                true,
            )
        })
        .collect();
    let problems = judge_all(&runs);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    let _ = std::fs::remove_dir_all(&d);
}
