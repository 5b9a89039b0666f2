//! Nothing wrong: a metric means what its name and docs say.

use super::habits::{ok, p, tmp};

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
