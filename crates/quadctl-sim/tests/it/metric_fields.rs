//! The metrics' names and values (`metric_fields`) against summary.json's keys.

use quadctl_sim::analysis::Metrics;
use quadctl_sim::metric_fields::MetricValue;

/// `fields()` lists every metric of `summary.json`, with the same values: a field added to
/// `Metrics` and not here fails.
#[test]
fn fields_are_the_summary_json_keys_and_values() {
    let m = Metrics {
        completed: true,
        failure: Some("x".into()),
        steps: 7,
        t_settle_e0_0p99_s: Some(0.5),
        rotor_range_n: [-1.0, 3.0],
        switch_rate_hz_window: [1.0, 2.0, 3.0, 4.0],
        ev_norm_rms_window: 0.25,
        ..Default::default()
    };
    let json = serde_json::to_value(&m).unwrap();
    let obj = json.as_object().unwrap();
    let names: Vec<&str> = m.fields().iter().map(|(n, _)| *n).collect();
    let mut keys: Vec<&str> = obj.keys().map(String::as_str).collect();
    let mut sorted = names.clone();
    keys.sort_unstable();
    sorted.sort_unstable();
    assert_eq!(keys, sorted);
    for (name, v) in m.fields() {
        let j = &obj[name];
        match v {
            MetricValue::Array(a) => {
                let ja: Vec<f64> = j
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert_eq!(a, ja.as_slice(), "{name}");
            }
            MetricValue::Text(t) => assert_eq!(t, j.as_str(), "{name}"),
            MetricValue::Bool(b) => assert_eq!(Some(b), j.as_bool(), "{name}"),
            MetricValue::Count(c) => assert_eq!(Some(c), j.as_u64(), "{name}"),
            MetricValue::Num(x) => assert_eq!(Some(x), j.as_f64(), "{name}"),
            MetricValue::Maybe(x) => assert_eq!(x, j.as_f64(), "{name}"),
        }
    }
    assert_eq!(m.value("rotor_range_n[1]"), Ok(3.0));
    assert_eq!(m.value("switch_rate_hz_window"), Ok(4.0));
    assert_eq!(m.value("completed"), Ok(1.0));
    assert!(m.value("t_settle_ez_1cm_s").unwrap().is_nan());
    assert!(
        m.value("rotor_range_n[2]")
            .unwrap_err()
            .contains("out of range")
    );
    assert!(
        m.value("nope")
            .unwrap_err()
            .contains("unknown metric `nope`")
    );
    // Text is named as such, and the list of choices offers only what `value` can give.
    assert!(
        m.value("failure")
            .unwrap_err()
            .contains("is text, not a number")
    );
    let listed = m.value("nope").unwrap_err();
    assert!(!listed.contains("failure"), "{listed}");
    assert!(listed.contains("completed"), "{listed}");
}
