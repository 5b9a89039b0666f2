//! The lane plumbing derived from the params' field lists (`quadctl_core::fields`): gathered
//! lanes are the runs, shared settings are lane 0's, casts round each field once.
use quadctl_core::baseline::se3::{Se3Kernel, Se3Params};
use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{AttitudeFilterInit, Xian2015Params};
use quadctl_core::position::{FlatGuards, OfbPositionParams};
use quadctl_core::scalar::{F32x8, F64x4, Lane};
use quadctl_core::switching::Switching;

/// Run `l`'s parameters: every kind of field differs between runs (scalars, vectors, `V̄`,
/// the switching width, the nested guards); the settings a batch shares do too, so that lane
/// 0's are seen to win.
fn ofb(l: usize) -> Xian2015Params<f64> {
    let x = l as f64;
    let mut p = Xian2015Params::paper(SMatrix::from_fn(|i, k| (i * 4 + k) as f64 + x / 8.0));
    p.k1 = Vector3::new(5.0 + x, 6.0 - x, 7.0 + 2.0 * x);
    p.k2 = 20.0 + x;
    p.nn_update_gain[9] = 50.0 + x;
    p.attitude_switch = Switching::Tanh { phi: 0.1 + x };
    p.guards.e0_min = 1e-2 * (1.0 + x);
    p.nn_enabled = l.is_multiple_of(2);
    p.attitude_filter_init = match l {
        0 => AttitudeFilterInit::RfZero,
        _ => AttitudeFilterInit::PZero,
    };
    p
}

fn shared_from_lane_0(p: &Xian2015Params<f64>) -> Xian2015Params<f64> {
    let mut q = *p;
    (q.nn_enabled, q.attitude_filter_init) = (true, AttitudeFilterInit::RfZero);
    q
}

fn round_trip<S: Lane<Element = f64>>() {
    let runs: [Xian2015Params<f64>; 8] = core::array::from_fn(ofb);
    let g = Xian2015Params::<S>::gather(&runs[..S::LANES]);
    for (l, run) in runs.iter().enumerate().take(S::LANES) {
        assert_eq!(g.lane(l), shared_from_lane_0(run), "lane {l}");
    }
    // A shorter slice repeats its last run.
    let g = Xian2015Params::<S>::gather(&runs[..2]);
    let last = S::LANES - 1;
    assert_eq!(g.lane(last), shared_from_lane_0(&runs[last.min(1)]));
}

#[test]
fn gathered_lanes_are_the_runs_and_shared_settings_are_lane_0s() {
    round_trip::<f64>();
    round_trip::<F64x4>();
    // f32 lanes from f32 runs, each field rounded once by `cast`.
    let runs: [Xian2015Params<f32>; 8] = core::array::from_fn(|l| ofb(l).cast());
    let g = Xian2015Params::<F32x8>::gather(&runs);
    for (l, run) in runs.iter().enumerate() {
        let mut want = *run;
        (want.nn_enabled, want.attitude_filter_init) = (true, AttitudeFilterInit::RfZero);
        assert_eq!(g.lane(l), want, "lane {l}");
    }
}

#[test]
fn cast_rounds_each_field_to_nearest_and_keeps_the_settings() {
    let p = ofb(3);
    let q = p.cast::<f32>();
    assert_eq!(q.k2, 23.0_f32);
    assert_eq!(q.vbar[(2, 1)], p.vbar[(2, 1)] as f32);
    assert_eq!(q.k1, p.k1.map(|v| v as f32));
    assert_eq!(q.attitude_switch, Switching::Tanh { phi: 3.1_f32 });
    assert_eq!(q.guards.e0_min, 0.04_f32);
    assert_eq!(
        (q.nn_enabled, q.attitude_filter_init),
        (false, AttitudeFilterInit::PZero)
    );
    assert_eq!(q.cast::<f64>().cast::<f32>(), q);
}

#[test]
fn nested_structs_and_switching_kinds_gather_field_by_field() {
    let k = |l: usize| {
        let mut p =
            Se3Params::<f64>::pole_placement(1.0 + l as f64, Vector3::repeat(0.01), 2.0, 8.0);
        p.k_r_nm.y += l as f64;
        Se3Kernel {
            params: p,
            guards: FlatGuards::new(0.1 * (1.0 + l as f64), 60.0 + l as f64).unwrap(),
        }
    };
    let runs: [Se3Kernel<f64>; 4] = core::array::from_fn(k);
    let g = Se3Kernel::<F64x4>::gather(&runs);
    for (l, run) in runs.iter().enumerate() {
        assert_eq!(g.lane(l), *run);
    }
    let pos = |l: usize| {
        let mut p = OfbPositionParams::<f64>::paper_like(1.0 + l as f64);
        p.lateral_switch = Switching::Saturation {
            phi: 0.5 + l as f64,
        };
        p
    };
    let g = OfbPositionParams::<F64x4>::gather_with(pos);
    for l in 0..4 {
        assert_eq!(g.lane(l), pos(l));
    }
}
