//! Issue #13 (tracker 16): progress bars on a terminal, safe output directories, shell habits
//! (`-o`, `-j`, `--json`, `--color`, completions, man page, `--version`), flag-named errors,
//! controller defaults, and messages that point at the cause.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub(super) fn quadctl(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(args)
        .env_remove("NO_COLOR")
        .output()
        .expect("quadctl runs")
}

pub(super) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadctl-habits-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(super) fn p(d: &Path) -> &str {
    d.to_str().unwrap()
}

pub(super) fn ok(args: &[&str]) -> Output {
    let o = quadctl(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Exit 1, no panic, every needle in stderr, none of `absent`.
pub(super) fn refused(args: &[&str], needles: &[&str], absent: &[&str]) -> String {
    let o = quadctl(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
    for n in absent {
        assert!(!err.contains(n), "{args:?}: `{n}` should not be in: {err}");
    }
    err
}

/// `quadctl -q campaign robustness-paper --runs RUNS -o OUT`, which must succeed.
pub(super) fn paper_campaign(runs: u32, out: &Path) {
    ok(&[
        "-q",
        "campaign",
        "robustness-paper",
        "--runs",
        &runs.to_string(),
        "-o",
        p(out),
    ]);
}

pub(super) const SHORT: [&str; 4] = ["--no-figures", "--set", "sim.t_final_s=0.5", "-q"];

pub(super) fn run_into(out: &Path, extra: &[&str]) -> Output {
    let mut a = vec!["run", "xian2015", "-o", p(out)];
    a.extend(SHORT);
    a.extend(extra);
    quadctl(&a)
}

/// Names in `dir` (hidden ones too).
pub(super) fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn output_directories_are_replaced_whole_and_foreign_ones_refused() {
    let d = tmp("outdir");
    let out = d.join("res");
    assert!(run_into(&out, &[]).status.success());
    assert!(out.join(".quadctl-output").is_file());
    // resolved.toml names the final directory, not the staging sibling it was written in.
    let head = std::fs::read_to_string(out.join("resolved.toml")).unwrap();
    let first = head.lines().next().unwrap();
    assert!(
        first.contains(&format!("quadctl run {}/resolved.toml", p(&out))),
        "{first}"
    );
    assert!(!first.contains("quadctl-partial"), "{first}");
    // quadctl's own output: replaced, stale files gone, no sibling left behind.
    std::fs::create_dir_all(out.join("figures")).unwrap();
    std::fs::write(out.join("figures/stale.svg"), "old").unwrap();
    assert!(run_into(&out, &[]).status.success());
    assert!(!out.join("figures/stale.svg").exists(), "stale file kept");
    assert_eq!(names(&d), ["res"], "staging or old directory left");
    // A directory quadctl did not write: refused and untouched, with --force too (it deleted a
    // home directory given as --out).
    let foreign = d.join("mine");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "keep").unwrap();
    for force in [&[][..], &["--force"]] {
        let o = run_into(&foreign, force);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("not empty and was not written by quadctl")
                && err.contains("`notes.txt`")
                && err.contains("even with --force"),
            "{err}"
        );
        assert_eq!(names(&foreign), ["notes.txt"]);
    }
    // Only quadctl's files without its marker (a copied summary): replaced with --force.
    let copied = d.join("copied");
    std::fs::create_dir_all(copied.join("figures")).unwrap();
    std::fs::write(copied.join("summary.json"), "{}").unwrap();
    std::fs::write(copied.join("figures/any.svg"), "<svg/>").unwrap();
    refused(&["run", "xian2015", "-o", p(&copied)], &["--force"], &[]);
    assert!(run_into(&copied, &["--force"]).status.success());
    assert!(copied.join(".quadctl-output").exists() && !copied.join("figures/any.svg").exists());
    std::fs::remove_dir_all(&copied).unwrap();
    // An empty directory is fine; a file is not a directory.
    let empty = d.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    assert!(run_into(&empty, &[]).status.success());
    let file = d.join("file");
    std::fs::write(&file, "x").unwrap();
    refused(
        &["run", "xian2015", "-o", p(&file)],
        &["exists and is not a directory"],
        &[],
    );
    // A rejected run leaves the previous output as it was, and no sibling.
    let before = std::fs::read(out.join("summary.json")).unwrap();
    refused(
        &["run", "xian2015", "-o", p(&out), "--set", "sim.step_s=0"],
        &["sim.step_s"],
        &[],
    );
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), before);
    assert_eq!(names(&d), ["empty", "file", "mine", "res"]);
    // The working directory itself is never replaced.
    let o = Command::new(env!("CARGO_BIN_EXE_quadctl"))
        .args(["run", "xian2015", "-o", ".", "--force"])
        .current_dir(&foreign)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("working directory"));
    // A campaign does not write into a foreign directory either.
    std::fs::create_dir_all(d.join("mine3")).unwrap();
    std::fs::write(d.join("mine3/x.txt"), "x").unwrap();
    refused(
        &[
            "campaign",
            "robustness-paper",
            "--runs",
            "2",
            "-o",
            p(&d.join("mine3")),
        ],
        &["not written by quadctl", "--force"],
        &[],
    );
}

#[test]
fn json_short_flags_version_completions_and_man() {
    let d = tmp("json");
    let out = d.join("r");
    let o = ok(&[
        "run",
        "xian2015",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.5",
        "--json",
        "-j",
        "1",
    ]);
    let v: serde_json::Value =
        serde_json::from_slice(&o.stdout).expect("stdout is one JSON document");
    let file: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v, file);
    assert_eq!(v["scenario"], "xian2015");
    // Other commands' JSON.
    let o = ok(&["presets", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["scenarios"].as_array().unwrap().len() >= 10);
    assert!(
        v["controllers"]
            .as_array()
            .unwrap()
            .iter()
            .any(|c| c == "pd-fullstate")
    );
    let o = ok(&["show", "xian2015", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["plant"]["mass_kg"], 2.0);
    let o = quadctl(&["check", "xian2015", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let conds = v["conditions"].as_array().unwrap();
    assert!(!conds.is_empty());
    let violated = conds.iter().any(|c| c["holds"] == false);
    assert_eq!(o.status.code(), Some(if violated { 3 } else { 0 }));
    let sw = d.join("sw");
    let o = ok(&[
        "sweep",
        "xian2015",
        "--param",
        "sim.t_final_s=0.5,1",
        "-o",
        p(&sw),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v,
        serde_json::from_slice::<serde_json::Value>(&std::fs::read(sw.join("sweep.json")).unwrap())
            .unwrap()
    );
    // --version names the commit.
    let o = ok(&["--version"]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.starts_with("quadctl 0.") && (s.contains("commit ") || s.contains("unknown commit")),
        "{s}"
    );
    // Completions and man pages from the same definition.
    for (shell, needle) in [
        ("bash", "complete"),
        ("zsh", "#compdef"),
        ("fish", "complete -c quadctl"),
    ] {
        let o = ok(&["completions", shell]);
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(
            s.contains(needle) && s.contains("reproduce"),
            "{shell}: {s}"
        );
    }
    let o = ok(&["man"]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(s.starts_with(".ie") || s.contains(".TH quadctl"), "{s}");
    assert!(s.contains("reproduce"));
    let m = d.join("man");
    ok(&["man", "-o", p(&m)]);
    for f in [
        "quadctl.1",
        "quadctl-run.1",
        "quadctl-campaign.1",
        "quadctl-campaign-merge.1",
    ] {
        let t = std::fs::read_to_string(m.join(f)).unwrap();
        assert!(t.contains(".TH"), "{f}");
    }
    // --color always: coloured also through a pipe (`never` and NO_COLOR: the terminal test).
    let o = quadctl(&["run", "nope", "-o", p(&out), "--color", "always"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("\u{1b}["));
}

#[test]
fn controller_defaults_are_shown() {
    let o = ok(&["show", "controller:pd-fullstate"]);
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(
        s.contains("[controller]") && s.contains("kind = \"pd-fullstate\""),
        "{s}"
    );
    // What is shown is what compare flies: it loads as the controller of a scenario.
    let text = ok(&["show", "xian2015"]).stdout;
    let text = String::from_utf8(text).unwrap();
    let start = text.find("[controller]").unwrap();
    let end = text[start + 1..]
        .find("\n[")
        .map_or(text.len(), |i| start + 1 + i);
    let end = if text[end..].starts_with("\n[controller.") {
        text[end + 1..]
            .find("\n[s")
            .map_or(text.len(), |i| end + 1 + i)
    } else {
        end
    };
    let d = tmp("ctl");
    let f = d.join("s.toml");
    std::fs::write(&f, format!("{}{}\n{}", &text[..start], s, &text[end..])).unwrap();
    let o = quadctl(&["check", p(&f)]);
    // check needs the paper's law: the baseline's table loads (the error is that it is not the
    // paper's law, not a parse error); `run` flies it.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("needs kind = \"xian2015-ofb\""), "{err}");
    let o = quadctl(&[
        "run",
        p(&f),
        "-o",
        p(&d.join("r")),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.2",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resolved = std::fs::read_to_string(d.join("r/resolved.toml")).unwrap();
    assert!(resolved.contains("kind = \"pd-fullstate\""), "{resolved}");
    let o = ok(&["show", "controllers"]);
    let s = String::from_utf8_lossy(&o.stdout);
    for k in [
        "xian2015-ofb",
        "geometric-so3",
        "rise-fullstate",
        "lee-se3",
        "px4-cascade",
    ] {
        assert!(s.contains(&format!("kind = \"{k}\"")), "{k}");
    }
    refused(
        &["show", "controller:pd"],
        &["unknown controller", "pd-fullstate"],
        &[],
    );
}

#[test]
fn messages_point_at_the_cause() {
    let d = tmp("msg");
    let out = d.join("out");
    let o = p(&out);
    let scenario = String::from_utf8(ok(&["show", "xian2015"]).stdout).unwrap();
    let write = |name: &str, body: &str| {
        let f = d.join(name);
        std::fs::write(&f, body).unwrap();
        f.to_string_lossy().into_owned()
    };
    // 1. An empty file.
    for f in ["/dev/null".to_string(), write("empty.toml", "")] {
        refused(
            &["run", &f, "-o", o],
            &["is empty", "`plant`", "`sim`"],
            &["missing field `name`"],
        );
    }
    let partial = write("partial.toml", "name = \"x\"\n[plant]\nmass_kg = 2.0\n");
    refused(
        &["run", &partial, "-o", o],
        &["has no", "`initial`", "`controller`"],
        &[],
    );
    // 2. A misspelt table.
    let f = write("simx.toml", &scenario.replace("\n[sim]", "\n[simx]"));
    refused(
        &["run", &f, "-o", o],
        &["`simx`", "did you mean `sim` for `simx`"],
        &[],
    );
    // 3. An overflowing quaternion is not a zero one.
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            o,
            "--set",
            "initial.q=[1e300,1e300,0,0]",
        ],
        &["initial.q", "overflows"],
        &["zero norm"],
    );
    // 4. log-uniform high = inf names `high`.
    let c = String::from_utf8(ok(&["show", "robustness-paper"]).stdout).unwrap();
    let f = write(
        "c.toml",
        &c.replacen(
            "kind = \"log-uniform\", low = 0.5, high = 2.0",
            "kind = \"log-uniform\", low = 0.5, high = inf",
            1,
        ),
    );
    refused(
        &["campaign", &f, "-o", o, "--runs", "2"],
        &["dist.high", "inf", "finite"],
        &["dist.low"],
    );
    // 5. A huge mass is refused up front, naming it.
    refused(
        &["run", "xian2015", "-o", o, "--set", "plant.mass_kg=1e308"],
        &["plant.mass_kg", "too large"],
        &["measurement"],
    );
    // 6. A V̄ written as a matrix.
    refused(
        &[
            "run",
            "xian2015",
            "-o",
            o,
            "--set",
            "controller.vbar=[[1,2],[3,4]]",
        ],
        &["controller.vbar", "kind"],
        &["variant identifier", "vbar[0]"],
    );
    // 8. Flags named as themselves.
    refused(
        &["campaign", "robustness-paper", "-o", o, "--shard", "3/2"],
        &["bad --shard `3/2`"],
        &["--set"],
    );
    refused(
        &["sweep", "xian2015", "--param", "foo", "-o", o],
        &["bad --param `foo`"],
        &["--set"],
    );
    refused(
        &["compare", "--controllers", "nope", "-o", o],
        &["bad --controllers `nope`"],
        &["bad --set"],
    );
    // 9. A long horizon names the horizon.
    refused(
        &["run", "xian2015", "-o", o, "--set", "sim.t_final_s=1e9"],
        &["`sim.t_final_s`", "shorten sim.t_final_s"],
        &["`sim.step_s` ="],
    );
    // 10. A short array inside a `kind` table keeps its path.
    let f = write(
        "short.toml",
        &scenario.replace(
            "amplitude_rad_s = [0.3, 0.3, 0.3]",
            "amplitude_rad_s = [0.3, 0.3]",
        ),
    );
    refused(
        &["run", &f, "-o", o],
        &["`reference.attitude.amplitude_rad_s`", "invalid length 2"],
        &[],
    );
    // 12. did you mean, for keys and preset names.
    refused(
        &["run", "xian2015", "-o", o, "--set", "controller.k1z=3"],
        &["did you mean `k1z_n`"],
        &[],
    );
    refused(
        &["run", "xian201", "-o", o],
        &["did you mean `xian2015`"],
        &[],
    );
    refused(
        &["show", "robustnes-paper"],
        &["did you mean `robustness-paper`"],
        &[],
    );
    assert!(!out.exists(), "a refused command wrote {}", out.display());
}

/// `script` runs the command on a pseudo-terminal: the bar is drawn there, not through a pipe,
/// and not with `--quiet`.
#[test]
fn progress_bars_on_a_terminal_only() {
    // util-linux `script` with a pseudo-terminal (Debian's, as on CI); skipped where it is not.
    let works = Command::new("script")
        .args(["-qefc", "true", "/dev/null"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !works {
        eprintln!("skipped: no util-linux `script` with a pseudo-terminal here");
        return;
    }
    let d = tmp("bar");
    let bin = env!("CARGO_BIN_EXE_quadctl");
    let on_tty = |args: &str| {
        let o = Command::new("script")
            .env("TERM", "xterm-256color")
            .env_remove("NO_COLOR")
            .args(["-qefc", &format!("{bin} {args}"), "/dev/null"])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    // A failing command's terminal transcript (`cmd` is the whole command line).
    let transcript = |cmd: &str| {
        let o = Command::new("script")
            .env("TERM", "xterm-256color")
            .env_remove("NO_COLOR")
            .args(["-qefc", cmd, "/dev/null"])
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    // Errors are coloured on a terminal, not with --color never, not with NO_COLOR.
    let bad = format!("{bin} run nope -o /nonexistent/x");
    assert!(
        transcript(&bad).contains("\u{1b}["),
        "no colour on a terminal"
    );
    assert!(!transcript(&format!("{bad} --color never")).contains("\u{1b}["));
    assert!(!transcript(&format!("env NO_COLOR=1 {bad}")).contains("\u{1b}["));
    let out = d.join("r");
    let run = format!(
        "run xian2015 -o {} --no-figures --set sim.t_final_s=20",
        p(&out)
    );
    let tty = on_tty(&run);
    assert!(
        tty.contains("ETA") && tty.contains("xian2015"),
        "no bar on a terminal: {tty}"
    );
    let quiet = on_tty(&format!("{run} --quiet"));
    assert!(!quiet.contains("ETA"), "a bar with --quiet: {quiet}");
    let piped = quadctl(&["run", "xian2015", "-o", p(&out), "--no-figures"]);
    assert!(!String::from_utf8_lossy(&piped.stderr).contains("ETA"));
    // compare and sweep draw one too.
    let tty = on_tty(&format!(
        "compare -o {} --controllers pd-fullstate,geometric-so3 --no-figures",
        p(&d.join("c"))
    ));
    assert!(tty.contains("ETA") && tty.contains("2 runs"), "{tty}");
    let tty = on_tty(&format!(
        "sweep xian2015 --param sim.t_final_s=5,10 -o {}",
        p(&d.join("s"))
    ));
    assert!(tty.contains("ETA"), "{tty}");
}

/// `quadctl schema` is the shipped docs/summary.schema.json (`QUADCTL_BLESS=1` rewrites it), and
/// a real summary.json is described by it: every key a property, every value of its type.
#[test]
fn summary_json_has_a_schema() {
    let o = ok(&["schema"]);
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/summary.schema.json");
    if std::env::var_os("QUADCTL_BLESS").is_some() {
        std::fs::write(&shipped, &o.stdout).unwrap();
    }
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        std::fs::read_to_string(&shipped).unwrap_or_default(),
        "docs/summary.schema.json is stale: QUADCTL_BLESS=1 cargo test -p quadctl --test it summary_json"
    );
    let schema: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let props = schema["properties"].as_object().expect("properties");
    let d = tmp("schema");
    let out = d.join("r");
    ok(&[
        "run",
        "xian2015",
        "-o",
        p(&out),
        "--no-figures",
        "--set",
        "sim.t_final_s=0.5",
        "-q",
    ]);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let types = |s: &serde_json::Value| -> Vec<String> {
        match &s["type"] {
            serde_json::Value::String(t) => vec![t.clone()],
            serde_json::Value::Array(a) => {
                a.iter().map(|t| t.as_str().unwrap().to_string()).collect()
            }
            _ => Vec::new(),
        }
    };
    let type_of = |v: &serde_json::Value| match v {
        serde_json::Value::Null => "null",
        serde_json::Value::Bool(_) => "boolean",
        serde_json::Value::Number(n) if n.is_u64() || n.is_i64() => "integer",
        serde_json::Value::Number(_) => "number",
        serde_json::Value::String(_) => "string",
        serde_json::Value::Array(_) => "array",
        serde_json::Value::Object(_) => "object",
    };
    let mut nulls = 0;
    for (k, v) in summary.as_object().unwrap() {
        let s = props
            .get(k)
            .unwrap_or_else(|| panic!("`{k}` of summary.json is not in the schema"));
        let allowed = types(s);
        let t = type_of(v);
        nulls += usize::from(t == "null");
        let fits = allowed
            .iter()
            .any(|a| a == t || (a == "number" && t == "integer"));
        assert!(fits, "`{k}` = {v} is {t}, the schema allows {allowed:?}");
        if t == "array" {
            for x in v.as_array().unwrap() {
                let it = types(&s["items"]);
                let tx = type_of(x);
                assert!(
                    it.iter()
                        .any(|a| a == tx || (a == "number" && tx == "integer")),
                    "`{k}` element {x}: {it:?}"
                );
            }
            // An array metric says what its elements are.
            let desc = s["description"].as_str().unwrap_or("");
            assert!(
                [
                    "per axis",
                    "per body axis",
                    "[min, max]",
                    "axes",
                    "interval",
                    "window",
                    "axis"
                ]
                .iter()
                .any(|w| desc.contains(w)),
                "`{k}`: the description does not say what the elements are: {desc}"
            );
        }
    }
    assert!(
        nulls > 0,
        "a 0.5 s run has metrics it cannot compute (null), and the schema allows them"
    );
    for k in [
        "scenario",
        "quadctl_version",
        "seed",
        "completed",
        "ev_norm_rms_window",
    ] {
        assert!(props.contains_key(k), "{k}");
    }
}

/// `run --format parquet`: timeseries.parquet holds the bits of timeseries.csv (which ryu writes
/// round-trip exact), in the same column order, with the quaternion convention in its metadata.
#[test]
fn run_writes_parquet_on_request() {
    use parquet::file::reader::{FileReader, SerializedFileReader};
    let d = tmp("parquet");
    let (c, q) = (d.join("csv"), d.join("pq"));
    // 66 001 rows: two row groups of at most 65 536.
    let common = [
        "--no-figures",
        "--set",
        "sim.t_final_s=6.6",
        "--set",
        "sim.record_rate_hz=10000",
        "-q",
    ];
    let mut a = vec!["run", "xian2015", "-o", p(&c)];
    a.extend(common);
    ok(&a);
    let mut a = vec!["run", "xian2015", "-o", p(&q), "--format", "parquet"];
    a.extend(common);
    ok(&a);
    assert!(!q.join("timeseries.csv").exists() && q.join("summary.json").exists());
    let file = std::fs::File::open(q.join("timeseries.parquet")).unwrap();
    let reader = SerializedFileReader::new(file).unwrap();
    let meta = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .unwrap()
        .clone();
    let conv = meta.iter().find(|k| k.key == "quadctl.quaternion").unwrap();
    assert!(conv.value.as_deref().unwrap().contains("scalar first"));
    assert!(
        reader.num_row_groups() > 1,
        "66 001 rows are more than one row group"
    );
    let schema = reader.metadata().file_metadata().schema_descr_ptr();
    let names: Vec<String> = schema
        .columns()
        .iter()
        .map(|c| c.name().to_string())
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for row in reader.get_row_iter(None).unwrap() {
        for (i, (_, f)) in row.unwrap().into_columns().into_iter().enumerate() {
            match f {
                parquet::record::Field::Double(x) => cols[i].push(x),
                other => panic!("{}: not a double: {other:?}", names[i]),
            }
        }
    }
    let mut r = csv::Reader::from_path(c.join("timeseries.csv")).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header, names);
    let mut n = 0;
    for (k, rec) in r.records().enumerate() {
        let rec = rec.unwrap();
        for (i, v) in rec.iter().enumerate() {
            let x: f64 = v.parse().unwrap();
            assert!(
                x.to_bits() == cols[i][k].to_bits() || (x.is_nan() && cols[i][k].is_nan()),
                "{} row {k}: csv {x} parquet {}",
                names[i],
                cols[i][k]
            );
        }
        n += 1;
    }
    assert_eq!(n, cols[0].len());
    let sizes = |f: &str, d: &Path| std::fs::metadata(d.join(f)).unwrap().len();
    assert!(sizes("timeseries.parquet", &q) < sizes("timeseries.csv", &c));
    // 132 MB of outputs: not left in the temporary directory by every run of the tests.
    std::fs::remove_dir_all(&d).unwrap();
}

/// Message 7: a damaged shard's runs.csv is a file that cannot be read, named with what differs
/// (not a "cannot write CSV").
#[test]
fn a_damaged_shard_is_named() {
    let d = tmp("shard");
    for k in [1, 2] {
        ok(&[
            "campaign",
            "robustness-paper",
            "--runs",
            "4",
            "--shard",
            &format!("{k}/2"),
            "-o",
            p(&d.join(format!("s{k}"))),
            "-q",
        ]);
    }
    let csv = d.join("s2/runs.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, &text[..300]).unwrap();
    let err = refused(
        &[
            "campaign",
            "merge",
            p(&d.join("s1")),
            p(&d.join("s2")),
            "-o",
            p(&d.join("m")),
        ],
        &["s2/runs.csv", "damaged", "run that shard again"],
        &["cannot write", "different columns (not the same campaign?)"],
    );
    assert!(err.contains("metric columns"), "{err}");
    // A value that is not a number in a number column: the row and the column.
    let mut r = csv::Reader::from_reader(text.as_bytes());
    let header = r.headers().unwrap().clone();
    let col = header
        .iter()
        .position(|h| h == "ev_norm_rms_window")
        .unwrap();
    let mut w = csv::Writer::from_path(&csv).unwrap();
    w.write_record(&header).unwrap();
    for (i, rec) in r.records().enumerate() {
        let mut rec: Vec<String> = rec.unwrap().iter().map(String::from).collect();
        if i == 0 {
            rec[col] = "abc".into();
        }
        w.write_record(&rec).unwrap();
    }
    w.flush().unwrap();
    refused(
        &[
            "campaign",
            "merge",
            p(&d.join("s1")),
            p(&d.join("s2")),
            "-o",
            p(&d.join("m")),
        ],
        &["cannot read", "row 1", "`abc`", "ev_norm_rms_window"],
        &["cannot write"],
    );
    assert!(!d.join("m").exists());
}
