//! A property test over the scenario's surface: every number of four presets (the paper's, the
//! realistic sampled one, a figure-8 and a min-snap course), set in turn to an extreme finite
//! value or NaN, is flown for 50 ms. Whatever the value, quadctl ends within a time and a
//! memory bound with exit 0, 1 (a message naming what is wrong) or 2 (a guard stopped the
//! run, which says so) — never a panic, a hang or a number printed with hundreds of digits —
//! and a value of the plant, the initial state, the reference or the step is refused before
//! the run (exit 1) rather than accepted and then stopped at the first step (exit 2).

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
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    let code = libc::WIFEXITED(status).then(|| libc::WEXITSTATUS(status));
    (code, wall, usage.ru_maxrss, err)
}

/// What is wrong with an outcome of [`measured`], if anything: a panic, a hang, exit 1 without a
/// message naming the value, exit 2 without saying where the run stopped (or at all, for a
/// value that validation can refuse: `refusable`), another exit code, a number printed with
/// every digit, more than 5 s or 512 MB.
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
        .or_else(|| (wall > Duration::from_secs(5)).then(|| format!("{wall:?}")))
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
