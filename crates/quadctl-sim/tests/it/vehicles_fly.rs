//! Issue #10, "done when": each built-in vehicle flies the paper's scenario with the paper's law
//! and every baseline, and the figure-8 of #9 with every law, without a hand-set gain: the
//! scenario moved by the similarity rule (`quadctl compare xian2015 --vehicle NAME`), each
//! contender with its defaults on the vehicle (`compare::default_controllers`).
//!
//! Bounds are 1.5x the values measured at this commit (the README's table), so that a change
//! that worsens tracking by half fails. The Crazyflie and the Hummingbird have 5 ms motor lag
//! and rotor limits; the paper's vehicle has neither, which is why it tracks more tightly.

use quadctl_sim::compare::{default_controllers, run_cases};
use quadctl_sim::presets;
use quadctl_sim::transfer::VehicleScaling;
use quadctl_sim::vehicle;

fn fly(preset: &str, vehicle_name: &str) -> Vec<(String, quadctl_sim::analysis::Metrics)> {
    let base = presets::load(preset, &[]).unwrap();
    let v = vehicle::builtin(vehicle_name).unwrap();
    let sc = base.on_vehicle(&v, VehicleScaling::Similar).unwrap();
    sc.validate().unwrap();
    let controllers = default_controllers(&sc);
    let entries = run_cases(&[(preset.to_string(), sc)], &controllers).unwrap();
    entries
        .iter()
        .map(|e| (e.controller.clone(), e.metrics().clone()))
        .collect()
}

/// `(controller, ev_norm_rms_window, ez_rms_window_m)` measured on the paper's scenario.
type AttAlt = [(&'static str, f64, f64); 5];

#[test]
fn every_vehicle_flies_the_papers_scenario_with_every_law() {
    let ideal: AttAlt = [
        ("xian2015-ofb", 1.60e-5, 8.38e-5),
        ("xian2015-ofb-nonn", 2.50e-5, 8.38e-5),
        ("pd-fullstate", 2.63e-3, 0.053),
        ("geometric-so3", 8.46e-4, 0.053),
        ("rise-fullstate", 6.37e-7, 7.10e-6),
    ];
    // The two real vehicles measure the same to three digits: the rule makes their closed
    // loops similar, and both have a 5 ms motor lag.
    let real: AttAlt = [
        ("xian2015-ofb", 1.17e-3, 6.60e-3),
        ("xian2015-ofb-nonn", 1.21e-3, 6.61e-3),
        ("pd-fullstate", 2.62e-3, 0.054),
        ("geometric-so3", 8.35e-4, 0.054),
        ("rise-fullstate", 5.03e-5, 6.52e-4),
    ];
    for (name, table) in [
        ("xian2015", ideal),
        ("crazyflie2", real),
        ("hummingbird", real),
    ] {
        let runs = fly("xian2015", name);
        assert_eq!(runs.len(), table.len(), "{name}");
        for ((c, m), (tc, ev, ez)) in runs.iter().zip(table) {
            assert_eq!(c, tc);
            assert!(m.completed, "{name}/{c} stopped");
            assert!(
                m.ev_norm_rms_window <= 1.5 * ev,
                "{name}/{c}: ev rms {:e} > 1.5 x {ev:e}",
                m.ev_norm_rms_window
            );
            assert!(
                m.ez_rms_window_m <= 1.5 * ez,
                "{name}/{c}: ez rms {:e} > 1.5 x {ez:e}",
                m.ez_rms_window_m
            );
        }
    }
}

#[test]
fn every_vehicle_flies_the_figure8_with_every_law() {
    // `(controller, pos_err_rms_window_m)`; the full-pose laws' 0.26-0.28 m is the paper's
    // vertical disturbance (92) against their 2 rad/s position poles (docs/position-loop.md).
    let ideal = [
        ("xian2015-ofb", 1.23e-3),
        ("xian2015-ofb-nonn", 1.22e-3),
        ("pd-fullstate", 2.27e-3),
        ("geometric-so3", 2.22e-3),
        ("rise-fullstate", 1.16e-3),
        ("lee-se3", 0.275),
        ("px4-cascade", 0.259),
    ];
    let real = [
        ("xian2015-ofb", 8.28e-3),
        ("xian2015-ofb-nonn", 8.53e-3),
        ("pd-fullstate", 7.82e-3),
        ("geometric-so3", 7.73e-3),
        ("rise-fullstate", 7.48e-3),
        ("lee-se3", 0.276),
        ("px4-cascade", 0.259),
    ];
    for (name, table) in [
        ("xian2015", ideal),
        ("crazyflie2", real),
        ("hummingbird", real),
    ] {
        let runs = fly("figure8", name);
        assert_eq!(runs.len(), table.len(), "{name}");
        for ((c, m), (tc, pos)) in runs.iter().zip(table) {
            assert_eq!(c, tc);
            assert!(m.completed, "{name}/{c} stopped");
            let p = m.pos_err_rms_window_m.unwrap();
            assert!(
                p <= 1.5 * pos,
                "{name}/{c}: position rms {p:e} > 1.5 x {pos:e}"
            );
        }
    }
}

/// The paper's gains as written (no scaling) on the Crazyflie do not fly: the failure the issue
/// reports, which the rule removes.
#[test]
fn unscaled_gains_fail_on_the_crazyflie() {
    let base = presets::load("xian2015", &[]).unwrap();
    let v = vehicle::builtin("crazyflie2").unwrap();
    let sc = base.on_vehicle(&v, VehicleScaling::None).unwrap();
    let runs = run_cases(&[("raw".into(), sc)], &["xian2015-ofb".to_string()]).unwrap();
    let m = runs[0].metrics();
    assert!(
        !m.completed || m.ev_norm_rms_window > 100.0 * 1.17e-3,
        "the paper's unscaled gains fly the Crazyflie: ev rms {:e}",
        m.ev_norm_rms_window
    );
}
