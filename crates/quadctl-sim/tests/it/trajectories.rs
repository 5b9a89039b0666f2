//! The trajectory library of issue #9: each derivative is the derivative of the one before
//! (central differences), the shapes are what they claim (start, radius, figure-8 extent, rest
//! at the ends), the minimum-snap spline passes its waypoints with continuous derivatives and
//! costs less snap than any other admissible path, and config errors name their key path.

use nalgebra::Vector3;
use quadctl_core::position::FlatSample;
use quadctl_sim::trajectory::{
    SplineEnds, Trajectory, TrajectoryRef, Waypoint, csv_spline, poly_jet,
};

fn build(r: TrajectoryRef) -> Trajectory {
    r.build("reference").unwrap()
}

fn library() -> Vec<(&'static str, Trajectory)> {
    vec![
        (
            "hover",
            build(TrajectoryRef::Hover {
                position_m: [1.0, 2.0, 3.0],
                yaw_rad: 0.4,
            }),
        ),
        (
            "step",
            build(TrajectoryRef::Step {
                from_m: [0.0, 0.0, 1.0],
                to_m: [2.0, -1.0, 2.5],
                start_s: 1.0,
                duration_s: 2.5,
                from_yaw_rad: 0.0,
                to_yaw_rad: 1.2,
            }),
        ),
        (
            "circle",
            build(TrajectoryRef::Circle {
                start_m: [0.5, 0.0, 1.0],
                radius_m: 1.5,
                period_s: 6.0,
                ramp_s: 2.0,
                yaw_rad: 0.3,
            }),
        ),
        (
            "lemniscate",
            build(TrajectoryRef::Lemniscate {
                center_m: [0.0, 0.0, 1.0],
                amplitude_m: 2.0,
                period_s: 9.0,
                ramp_s: 3.0,
                yaw_rad: 0.0,
            }),
        ),
        ("min-snap", build(course())),
    ]
}

fn course() -> TrajectoryRef {
    let w = |p: [f64; 3], yaw_rad: f64| Waypoint {
        position_m: p,
        yaw_rad,
    };
    TrajectoryRef::MinSnap {
        waypoints: vec![
            w([0.0, 0.0, 1.0], 0.0),
            w([2.0, 0.0, 1.5], 0.5),
            w([2.0, 2.0, 2.0], 1.0),
            w([0.0, 2.0, 1.5], 0.5),
            w([0.0, 0.0, 1.0], 0.0),
        ],
        segment_times_s: vec![2.0, 2.5, 2.0, 3.0],
        start_s: 1.0,
        ends: SplineEnds::Rest,
    }
}

fn derivs(s: &FlatSample<f64>) -> [Vector3<f64>; 5] {
    [s.p_m, s.v_m_s, s.a_m_s2, s.j_m_s3, s.s_m_s4]
}

#[test]
fn each_derivative_is_the_derivative_of_the_one_before() {
    let h = 1e-5;
    for (name, tr) in library() {
        let mut worst = [0.0f64; 6];
        for k in 0..1200 {
            // Off the knots and phase boundaries by construction (t = 0.0123 + k·0.01).
            let t = 0.0123 + k as f64 * 0.01;
            let (a, b, c) = (tr.at(t - h), tr.at(t), tr.at(t + h));
            let (da, dc, db) = (derivs(&a), derivs(&c), derivs(&b));
            for n in 0..4 {
                let fd = (dc[n] - da[n]) / (2.0 * h);
                let scale = 1.0 + db[n + 1].amax();
                worst[n] = worst[n].max((fd - db[n + 1]).amax() / scale);
            }
            let yfd = (c.yaw_rad - a.yaw_rad) / (2.0 * h);
            worst[4] = worst[4].max((yfd - b.yaw_rate_rad_s).abs());
            let yfd2 = (c.yaw_rate_rad_s - a.yaw_rate_rad_s) / (2.0 * h);
            worst[5] = worst[5].max((yfd2 - b.yaw_acc_rad_s2).abs());
        }
        // Central differences at h = 1e-5: ≈ 1e-9 relative; a wrong term is O(1).
        assert!(worst.iter().all(|w| *w < 1e-6), "{name}: {worst:?}");
    }
}

#[test]
fn shapes_start_where_they_say_and_keep_their_size() {
    for ((name, tr), start) in library().into_iter().zip([0.0, 1.0, 0.0, 0.0, 1.0]) {
        // Every trajectory starts at rest (the ramps and the rest-to-rest profiles): 1 ms after
        // its start it has barely moved (derivatives 1–3 vanish there; ∝ t⁴ or faster), while
        // 0.5 s after it moves.
        let s0 = tr.at(start + 1e-3);
        assert!(
            s0.v_m_s.norm() < 1e-8 && s0.a_m_s2.norm() < 1e-5,
            "{name}: {s0:?}"
        );
        if name != "hover" {
            assert!(tr.at(start + 0.5).v_m_s.norm() > 1e-2, "{name}");
        }
    }
    let lib = library();
    let circle = &lib[2].1;
    let lem = &lib[3].1;
    let (mut rmax, mut rmin, mut xmax, mut ymax) = (0.0f64, f64::MAX, 0.0f64, 0.0f64);
    for k in 0..20_000 {
        let t = k as f64 * 1e-3;
        let c = circle.at(t).p_m - Vector3::new(-1.0, 0.0, 1.0); // centre = start − r x̂
        rmax = rmax.max(c.norm());
        rmin = rmin.min(c.norm());
        let l = lem.at(t).p_m;
        xmax = xmax.max(l.x.abs());
        ymax = ymax.max(l.y.abs());
        assert!((l.z - 1.0).abs() < 1e-15);
    }
    assert!((rmax - 1.5).abs() < 1e-12 && (rmin - 1.5).abs() < 1e-12);
    assert!(
        (xmax - 2.0).abs() < 1e-4 && (ymax - 1.0).abs() < 1e-4,
        "{xmax} {ymax}"
    );
    // At full rate the circle's speed is 2πr/period.
    let v = circle.at(10.0).v_m_s.norm();
    assert!(
        (v - core::f64::consts::TAU * 1.5 / 6.0).abs() < 1e-12,
        "{v}"
    );
    // The step ends where it says, at rest, yaw included.
    let st = lib[1].1.at(3.5);
    assert!((st.p_m - Vector3::new(2.0, -1.0, 2.5)).norm() < 1e-15 && st.v_m_s.norm() == 0.0);
    assert!((st.yaw_rad - 1.2).abs() < 1e-15);
    let mid = lib[1].1.at(2.25);
    assert!(
        (mid.p_m - Vector3::new(1.0, -0.5, 1.75)).norm() < 1e-12,
        "symmetric profile"
    );
}

#[test]
fn min_snap_passes_its_waypoints_smoothly_and_at_rest() {
    let tr = build(course());
    let TrajectoryRef::MinSnap {
        waypoints,
        segment_times_s,
        start_s,
        ..
    } = course()
    else {
        unreachable!()
    };
    let mut t = start_s;
    let mut knots = vec![t];
    for d in &segment_times_s {
        t += d;
        knots.push(t);
    }
    for (w, &tk) in waypoints.iter().zip(&knots) {
        let s = tr.at(tk);
        assert!((s.p_m - Vector3::from(w.position_m)).norm() < 1e-12, "{tk}");
        assert!((s.yaw_rad - w.yaw_rad).abs() < 1e-12);
    }
    for end in [knots[0], *knots.last().unwrap()] {
        // The polynomial at the end knot itself (the span includes its ends).
        let s = tr.at(end);
        assert!(s.v_m_s.norm() < 1e-12 && s.a_m_s2.norm() < 1e-12 && s.j_m_s3.norm() < 1e-12);
        assert!(
            s.s_m_s4.norm() > 1e-3,
            "snap is free at a rest end: {:?}",
            s.s_m_s4
        );
    }
    // Across each interior knot, derivatives 1–4 are continuous (the spline is C⁶).
    for &tk in &knots[1..knots.len() - 1] {
        let (l, r) = (derivs(&tr.at(tk - 1e-9)), derivs(&tr.at(tk + 1e-9)));
        for n in 1..5 {
            assert!(
                (l[n] - r[n]).amax() < 1e-6 * (1.0 + l[n].amax()),
                "{tk}: d{n}"
            );
        }
    }
}

/// The coefficients of `p·q` (ascending powers).
fn pmul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.len() + q.len() - 1];
    for (i, a) in p.iter().enumerate() {
        for (j, b) in q.iter().enumerate() {
            r[i + j] += a * b;
        }
    }
    r
}

/// `(x(L − x))⁵` in ascending powers of `x`.
fn bump5(l: f64) -> Vec<f64> {
    let mut r = vec![1.0];
    for _ in 0..5 {
        r = pmul(&r, &[0.0, l, -1.0]);
    }
    r
}

/// `∫ p⁗·δ⁗` and `∫ ‖δ⁗‖²` for `δ = v b(t)`, `b` the polynomial `coef` in `x = t − t0` on
/// `[t0, t1]` (zero elsewhere), by Simpson's rule.
fn cross_and_own(tr: &Trajectory, coef: &[f64], t0: f64, t1: f64) -> (f64, f64) {
    let v = Vector3::new(0.3, -0.7, 0.2);
    let n = 20_000;
    let h = (t1 - t0) / n as f64;
    let (mut cross, mut own) = (0.0, 0.0);
    for i in 0..=n {
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        let t = t0 + i as f64 * h;
        let d4 = v * poly_jet(coef, t - t0, 1.0).0[4];
        cross += w * tr.at(t).s_m_s4.dot(&d4);
        own += w * d4.norm_squared();
    }
    (cross * h / 3.0, own * h / 3.0)
}

#[test]
fn min_snap_is_stationary_against_every_admissible_perturbation() {
    // At the optimum of ∫‖p⁗‖², ∫ p⁗·δ⁗ = 0 for every admissible δ (zero at the waypoints; at
    // a rest end also δ′, δ″, δ‴ zero). Integrating by parts across a knot leaves the jumps of
    // p⁽⁵⁾, p⁽⁶⁾ times δ″, δ′ there: bumps that straddle a knot with δ(t_k) = 0 but δ′, δ″ ≠ 0
    // test the continuity of derivatives 5 and 6; bumps at a natural end, with δ = 0 but
    // δ′, δ″, δ‴ ≠ 0 there, test its free-end conditions. Measured ≤ 1e-16 of the bump's own
    // cost; a 5th/6th-derivative continuity row scaled wrongly gives 5e-5 to 3e-4.
    let tr = build(course());
    // Knots at 1, 3, 5.5, 7.5, 10.5 s.
    for (t0, tk, t1) in [(2.0, 3.0, 4.5), (4.6, 5.5, 6.1), (6.5, 7.5, 9.0)] {
        let coef = pmul(&[-(tk - t0), 1.0], &bump5(t1 - t0)); // (x − (t_k − t0)) (x(L − x))⁵
        let (cross, own) = cross_and_own(&tr, &coef, t0, t1);
        eprintln!("bump across {tk} s: cross {cross:.1e}, own {own:.1e}");
        assert!(
            own > 1e-3 && cross.abs() < 1e-4 * own,
            "knot {tk}: {cross:e} vs {own:e}"
        );
    }
    // Natural ends: δ = (t − t_s)(t1 − t)⁵, zero at the end knot but moving there.
    let TrajectoryRef::MinSnap {
        waypoints,
        segment_times_s,
        start_s,
        ..
    } = course()
    else {
        unreachable!()
    };
    let natural = build(TrajectoryRef::MinSnap {
        waypoints,
        segment_times_s,
        start_s,
        ends: SplineEnds::Natural,
    });
    let mut tail = vec![1.0];
    for _ in 0..5 {
        tail = pmul(&tail, &[1.5, -1.0]); // (1.5 − x)⁵
    }
    let coef = pmul(&[0.0, 1.0], &tail); // x (1.5 − x)⁵ on [1, 2.5]
    let (cross, own) = cross_and_own(&natural, &coef, 1.0, 2.5);
    eprintln!("bump at the natural start: cross {cross:.1e}, own {own:.1e}");
    assert!(
        cross.abs() < 1e-4 * own,
        "natural start: {cross:e} vs {own:e}"
    );
    // The same bump against the rest-ended spline is not admissible (δ′ ≠ 0 at a rest end) and
    // is not orthogonal: the test tells the two end conditions apart.
    let (cross_rest, own) = cross_and_own(&tr, &coef, 1.0, 2.5);
    eprintln!("the same bump at the rest start: cross {cross_rest:.1e}, own {own:.1e}");
    assert!(cross_rest.abs() > 1e-3 * own, "{cross_rest:e} vs {own:e}");
}

#[test]
fn config_errors_name_the_key_path() {
    let bad = |toml: &str| -> String {
        let r: TrajectoryRef = toml::from_str(toml).unwrap();
        r.build("reference").unwrap_err().to_string()
    };
    let e = bad("kind = \"circle\"\nstart_m = [0, 0, 1]\nradius_m = -1\nperiod_s = 5");
    assert!(
        e.contains("reference.radius_m") && e.contains("positive"),
        "{e}"
    );
    let e = bad(
        "kind = \"lemniscate\"\ncenter_m = [0, 0, 1]\namplitude_m = 1\nperiod_s = 5\nramp_s = -2",
    );
    assert!(e.contains("reference.ramp_s"), "{e}");
    let e = bad("kind = \"hover\"\nposition_m = [0, nan, 1]");
    assert!(e.contains("reference.position_m[1]"), "{e}");
    let e = bad(
        "kind = \"min-snap\"\nsegment_times_s = [1.0, 0.0]\nwaypoints = [{position_m = [0,0,1]}, {position_m = [1,0,1]}, {position_m = [1,1,1]}]",
    );
    assert!(e.contains("reference.segment_times_s[1]"), "{e}");
    let e = bad(
        "kind = \"min-snap\"\nsegment_times_s = [1.0]\nwaypoints = [{position_m = [0,0,1]}, {position_m = [1,inf,1]}]",
    );
    assert!(e.contains("reference.waypoints[1].position_m[1]"), "{e}");
    let e = bad(
        "kind = \"min-snap\"\nsegment_times_s = [1.0, 2.0]\nwaypoints = [{position_m = [0,0,1]}, {position_m = [1,0,1]}]",
    );
    assert!(
        e.contains("reference.segment_times_s") && e.contains("one entry fewer"),
        "{e}"
    );
    let unknown = toml::from_str::<TrajectoryRef>("kind = \"circle\"\nradius = 1");
    assert!(unknown.is_err());
}

/// A figure-8 sampled at `hz` as a `t,x,y,z,yaw` CSV text.
fn lemniscate_csv(hz: f64, seconds: f64) -> (String, Trajectory) {
    let lem = build(TrajectoryRef::Lemniscate {
        center_m: [0.0, 0.0, 1.0],
        amplitude_m: 2.0,
        period_s: 9.0,
        ramp_s: 0.0,
        yaw_rad: 0.0,
    });
    let mut text = String::from("t,x,y,z,yaw\n");
    let n = (seconds * hz).round() as usize;
    for i in 0..=n {
        let t = i as f64 / hz;
        let p = lem.at(t).p_m;
        text.push_str(&format!("{t},{},{},{},{}\n", p.x, p.y, p.z, 0.1 * t));
    }
    (text, lem)
}

#[test]
fn a_csv_path_is_interpolated_to_snap() {
    // A figure-8 sampled at 50 Hz, through the spline with natural ends: between the samples
    // the spline stays on the analytic curve and its derivatives on the curve's (away from the
    // ends, where the natural conditions differ from the curve's).
    let (text, lem) = lemniscate_csv(50.0, 20.0);
    let sp = csv_spline(&text, "reference.path", SplineEnds::Natural).unwrap();
    let mut worst = [0.0f64; 5];
    for k in 0..1500 {
        let t = 2.0 + k as f64 * 0.0107; // off the knots
        let j = sp.at(t);
        let want = lem.at(t);
        let w = [want.p_m, want.v_m_s, want.a_m_s2, want.j_m_s3, want.s_m_s4];
        for d in 0..5 {
            let got = Vector3::new(j[0].0[d], j[1].0[d], j[2].0[d]);
            worst[d] = worst[d].max((got - w[d]).amax() / (1.0 + w[d].amax()));
        }
        assert!((j[3].0[0] - 0.1 * t).abs() < 1e-12 && (j[3].0[1] - 0.1).abs() < 1e-9);
    }
    eprintln!("CSV at 50 Hz vs the curve (relative, position…snap): {worst:?}");
    // A C⁶ spline at h = 0.02 s of a curve with frequency ≈ 1.4 rad/s: ≈ (ωh)⁸ ≈ 4e-13 in
    // position (measured 1.6e-15, 1.5e-11 in acceleration, 2.4e-7 in snap).
    assert!(
        worst[0] < 1e-12 && worst[2] < 1e-9 && worst[4] < 1e-5,
        "{worst:?}"
    );
    // Through the file via the config, and a long file builds in linear time.
    let dir = std::env::temp_dir().join(format!("quadctl-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (long, _) = lemniscate_csv(1000.0, 20.0); // 20,001 rows
    let file = dir.join("long.csv");
    std::fs::write(&file, long).unwrap();
    let t0 = std::time::Instant::now();
    let tr = build(TrajectoryRef::Csv {
        path: file.to_string_lossy().into(),
        ends: SplineEnds::Rest,
    });
    let dt = t0.elapsed().as_secs_f64();
    eprintln!("20,001-row CSV built in {dt:.3} s");
    assert!((tr.at(7.3).p_m - lem.at(7.3).p_m).amax() < 1e-9);
    assert!(dt < 5.0, "20,001 rows took {dt} s");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_irregularly_sampled_csv_with_a_wrapping_yaw_is_interpolated() {
    // Times jittered by up to ±40 % (neighbouring durations in a ratio up to 2.3, so the
    // continuity rows carry ratio⁶ ≈ 150 before scaling) and a yaw logged in [−π, π).
    let lem = build(TrajectoryRef::Lemniscate {
        center_m: [0.0, 0.0, 1.0],
        amplitude_m: 2.0,
        period_s: 9.0,
        ramp_s: 0.0,
        yaw_rad: 0.0,
    });
    let pi = core::f64::consts::PI;
    let mut text = String::from("t,x,y,z,yaw\n");
    let (mut t, mut k) = (0.0, 0u64);
    while t < 20.0 {
        let p = lem.at(t).p_m;
        let logged = (0.8 * t + pi).rem_euclid(2.0 * pi) - pi; // 0.8 rad/s: several turns
        text.push_str(&format!("{t},{},{},{},{logged}\n", p.x, p.y, p.z));
        k += 1;
        t += 0.02 * (1.0 + 0.4 * ((k * 7919 % 1000) as f64 / 500.0 - 1.0));
    }
    let sp = csv_spline(&text, "reference.path", SplineEnds::Natural).unwrap();
    let mut worst = [0.0f64; 3];
    for i in 0..1500 {
        let t = 2.0 + i as f64 * 0.0107;
        let j = sp.at(t);
        let want = lem.at(t);
        let got = |d: usize| Vector3::new(j[0].0[d], j[1].0[d], j[2].0[d]);
        worst[0] = worst[0].max((got(0) - want.p_m).amax());
        worst[1] = worst[1].max((got(2) - want.a_m_s2).amax());
        worst[2] = worst[2].max((j[3].0[0] - 0.8 * t).abs() + (j[3].0[1] - 0.8).abs());
    }
    eprintln!(
        "irregular CSV: position {:.1e}, acceleration {:.1e}, yaw {:.1e}",
        worst[0], worst[1], worst[2]
    );
    assert!(
        worst[0] < 1e-9 && worst[1] < 1e-5 && worst[2] < 1e-6,
        "{worst:?}"
    );
}

#[test]
fn csv_errors_name_the_file_key_and_line() {
    let bad = |text: &str| {
        csv_spline(text, "reference.path", SplineEnds::Rest)
            .unwrap_err()
            .to_string()
    };
    let e = bad("");
    assert!(e.contains("reference.path") && e.contains("empty"), "{e}");
    let e = bad("time,x,y,z,yaw\n0,0,0,0,0\n1,1,1,1,1\n");
    assert!(e.contains("header"), "{e}");
    let e = bad("t,x,y,z,yaw\n0,0,0,0,0\n1,1,nan,1,1\n");
    assert!(e.contains("line 3") && e.contains("finite"), "{e}");
    let e = bad("t,x,y,z,yaw\n0,0,0,0,0\n0,1,1,1,1\n");
    assert!(e.contains("line 3") && e.contains("increase"), "{e}");
    let e = bad("t,x,y,z,yaw\n0,0,0,0\n");
    assert!(e.contains("line 2") && e.contains("5 values"), "{e}");
    let e = bad("t,x,y,z,yaw\n0,0,0,0,0\n");
    assert!(e.contains("at least 2 rows"), "{e}");
    let missing = TrajectoryRef::Csv {
        path: "/nonexistent/quadctl/path.csv".into(),
        ends: SplineEnds::Rest,
    }
    .build("reference")
    .unwrap_err()
    .to_string();
    assert!(
        missing.contains("reference.path") && missing.contains("cannot read"),
        "{missing}"
    );
}
