//! The position loop of issue #9 on the 6-DOF plant: Lee et al.'s SE(3) law stays on a figure-8
//! it starts on (the implementation test); the output-feedback position loop flies hover, step,
//! circle and figure-8 around each attitude law; the (q_d, ω_d) it hands the attitude law obey
//! (7) along the run.
//!
//! The loop here is the joint RK4 of the continuous mode (plant and controller state together,
//! `sgn` held per step), written out so the test sees every stage's target.

use crate::common;

use nalgebra::Vector3;
use quadctl_core::baseline::FullStateMeasurement;
use quadctl_core::baseline::px4::{Px4Cascade, Px4Params};
use quadctl_core::baseline::se3::{FullPoseMeasurement, LeeSe3, Se3Input, Se3Params};
use quadctl_core::ode::{OdeState, rk4_step};
use quadctl_core::ofb::OutputMeasurement;
use quadctl_core::position::{
    AttitudeLaw, AttitudeTarget, FlatSample, ForceJet, OfbPositionParams, PositionInput,
    PositionLoop, attitude_from_force,
};
use quadctl_core::{ControlError, Controller, Quat};
use quadctl_sim::compare;
use quadctl_sim::law::AnyLaw;
use quadctl_sim::plant::{PlantLanes, PlantModel, PlantParams, PlantState};
use quadctl_sim::trajectory::{Trajectory, TrajectoryRef};

#[derive(Clone, Copy)]
struct Joint<X> {
    plant: PlantState,
    ctl: X,
    /// `q_d` integrated with (7) from the law's `ω_d`.
    q_int: Quat<f64>,
}

impl<X: OdeState<f64>> OdeState<f64> for Joint<X> {
    fn add_scaled(&self, k: f64, d: &Self) -> Self {
        Joint {
            plant: self.plant.add_scaled(k, &d.plant),
            ctl: self.ctl.add_scaled(k, &d.ctl),
            q_int: self.q_int.add_scaled(k, &d.q_int),
        }
    }
}

/// The paper's vehicle, 6-DOF; `drag = false` removes `k_z` and `N(ω)` (Lee et al.'s model).
fn vehicle(drag: bool) -> PlantParams {
    let sc = common::scenario("xian2015", &[]);
    let mut p = sc.build().unwrap().plant().params;
    p.model = PlantModel::SixDof;
    if !drag {
        p.kz_n_s_per_m = 0.0;
        p.damping_g = [0.0; 6];
    }
    p
}

/// The law of `kind` as the scenario configures it (the presets' gains).
fn law(kind: &str) -> AnyLaw {
    let base = common::scenario("xian2015", &[]);
    let sc = if kind == "xian2015-ofb" {
        base
    } else {
        compare::with_controller(&base, kind).unwrap()
    };
    sc.law().unwrap()
}

struct Flight {
    /// `(t, p − p_d)` at every step start.
    errors: Vec<(f64, Vector3<f64>)>,
    /// Largest `|q_int − q_d|` (up to sign) at the step starts.
    qd_drift: f64,
}

impl Flight {
    fn rms_after(&self, t0: f64) -> f64 {
        let e: Vec<f64> = self
            .errors
            .iter()
            .filter(|(t, _)| *t >= t0)
            .map(|(_, e)| e.norm_squared())
            .collect();
        (e.iter().sum::<f64>() / e.len() as f64).sqrt()
    }
    fn max_after(&self, t0: f64) -> f64 {
        self.errors
            .iter()
            .filter(|(t, _)| *t >= t0)
            .map(|(_, e)| e.norm())
            .fold(0.0, f64::max)
    }
}

fn qdist(a: &Quat<f64>, b: &Quat<f64>) -> f64 {
    let d = |s: f64| ((a.w - s * b.w).powi(2) + (a.v - b.v * s).norm_squared()).sqrt();
    d(1.0).min(d(-1.0))
}

/// Flies `ctl` for `t_final` s at step `h`, the input built from the true state and the
/// reference by `input`, the target read from the diagnostics by `target`.
#[allow(clippy::too_many_arguments)]
fn fly<C: Controller<f64>>(
    ctl: &C,
    params: &PlantParams,
    x0: PlantState,
    traj: &Trajectory,
    h: f64,
    t_final: f64,
    input: impl Fn(&PlantState, &FlatSample<f64>) -> C::Input,
    target: impl Fn(&C::Diag) -> AttitudeTarget<f64>,
    dist: &Disturbance,
) -> Result<Flight, ControlError> {
    let plant = PlantLanes::<f64>::gather(&[params]);
    let in0 = input(&x0, &traj.at(0.0));
    let c0 = ctl.initial_state(&in0)?;
    let q0 = target(
        &ctl.eval(&c0, &in0, &ctl.hold(&c0, &ctl.prepare(&in0)?))?
            .diag,
    )
    .q_d;
    let mut x = Joint {
        plant: x0,
        ctl: c0,
        q_int: q0,
    };
    let mut flight = Flight {
        errors: Vec::new(),
        qd_drift: 0.0,
    };
    let steps = (t_final / h).round() as u64;
    for k in 0..steps {
        let t = k as f64 * h;
        let r = traj.at(t);
        let inp = input(&x.plant, &r);
        let hold = ctl.hold(&x.ctl, &ctl.prepare(&inp)?);
        let e1 = ctl.eval(&x.ctl, &inp, &hold)?;
        flight.errors.push((t, plant_pos(&x.plant) - r.p_m));
        flight.qd_drift = flight.qd_drift.max(qdist(&x.q_int, &target(&e1.diag).q_d));
        x = rk4_step(&x, h, None, |s, xs: &Joint<C::State>| {
            let ts = s.time(t, h);
            let e = ctl.eval(&xs.ctl, &input(&xs.plant, &traj.at(ts)), &hold)?;
            let (tau, f) = dist.at(ts);
            let mut dp = plant.derivative(&xs.plant, &e.command, &tau, f.z);
            dp.xy_dot_m_s[0] += f.x / params.mass_kg;
            dp.xy_dot_m_s[1] += f.y / params.mass_kg;
            Ok::<_, ControlError>(Joint {
                plant: dp,
                ctl: e.derivative,
                q_int: xs.q_int.kinematics(&target(&e.diag).omega_d_rad_s),
            })
        })?;
        x.plant.q = x.plant.q.normalized().unwrap();
    }
    Ok(flight)
}

/// External torque (body) and force (inertial) on the vehicle.
#[derive(Clone, Copy)]
enum Disturbance {
    None,
    /// The paper's (92): `0.2 sin t` N·m on each axis and `4 sin t` N on z.
    Paper,
    /// A lateral gust: 2 N along x from 5 s to 7 s (rest-to-rest rise and fall over 0.5 s),
    /// with the paper's (92).
    Gust,
}

impl Disturbance {
    fn at(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let paper = (
            Vector3::repeat(0.2 * t.sin()),
            Vector3::new(0.0, 0.0, 4.0 * t.sin()),
        );
        match self {
            Disturbance::None => (Vector3::zeros(), Vector3::zeros()),
            Disturbance::Paper => paper,
            Disturbance::Gust => {
                let s = |t0: f64| ((t - t0) / 0.5).clamp(0.0, 1.0);
                let ramp = |x: f64| x * x * (3.0 - 2.0 * x);
                let g = 2.0 * (ramp(s(5.0)) - ramp(s(7.0)));
                (paper.0, paper.1 + Vector3::new(g, 0.0, 0.0))
            }
        }
    }
}

fn plant_pos(x: &PlantState) -> Vector3<f64> {
    Vector3::new(x.xy_m[0], x.xy_m[1], x.z_m)
}

/// At rest at `p` (level, yaw 0).
fn at_rest(p: Vector3<f64>) -> PlantState {
    PlantState {
        q: Quat::identity(),
        omega_rad_s: Vector3::zeros(),
        z_m: p.z,
        zdot_m_s: 0.0,
        xy_m: [p.x, p.y],
        xy_dot_m_s: [0.0; 2],
    }
}

fn figure8(peak_m_s: f64, ramp_s: f64) -> Trajectory {
    // Gerono: peak speed A ω √2 at the centre.
    let a = 2.0;
    let w = peak_m_s / (a * 2f64.sqrt());
    TrajectoryRef::Lemniscate {
        center_m: [0.0, 0.0, 1.0],
        amplitude_m: a,
        period_s: core::f64::consts::TAU / w,
        ramp_s,
        yaw_rad: 0.0,
    }
    .build("reference")
    .unwrap()
}

#[test]
fn se3_started_on_a_figure8_stays_on_it() {
    // Model known, no drag or disturbance, started on the trajectory (p, v, q = q_d, ω = ω_d):
    // the errors stay at the integration error.
    let p = vehicle(false);
    let traj = figure8(3.0, 0.0);
    let gains = Se3Params::pole_placement(p.mass_kg, p.inertia_kg_m2, 2.0, 8.0);
    let ctl = LeeSe3::new(gains).unwrap();
    let r0 = traj.at(0.0);
    let mut f = r0.a_m_s2 * p.mass_kg;
    f.z += p.mass_kg * p.gravity_m_s2;
    let start = attitude_from_force(
        &ForceJet {
            f_n: f,
            f_dot: r0.j_m_s3 * p.mass_kg,
            f_ddot: r0.s_m_s4 * p.mass_kg,
        },
        [r0.yaw_rad, r0.yaw_rate_rad_s, r0.yaw_acc_rad_s2],
        &Quat::identity(),
    );
    let x0 = PlantState {
        q: start.target.q_d,
        omega_rad_s: start.target.omega_d_rad_s,
        z_m: r0.p_m.z,
        zdot_m_s: r0.v_m_s.z,
        xy_m: [r0.p_m.x, r0.p_m.y],
        xy_dot_m_s: [r0.v_m_s.x, r0.v_m_s.y],
    };
    let fl = fly(
        &ctl,
        &p,
        x0,
        &traj,
        1e-3,
        20.0,
        full_pose,
        |d| d.target,
        &Disturbance::None,
    )
    .unwrap();
    let worst = fl.max_after(0.0);
    eprintln!(
        "SE(3) on the figure-8: worst {worst:.2e} m, q_d drift {:.1e}",
        fl.qd_drift
    );
    assert!(worst < 1e-6, "SE(3) left the figure-8 by {worst:e} m");
    assert!(fl.qd_drift < 1e-6, "{:e}", fl.qd_drift);
    // From 0.5 m off and at rest, the model-based Ḟ, F̈ are the true derivatives of F along the
    // flight (model known): (7) integrated with ω_d stays on q_d.
    let mut off = x0;
    off.xy_m[0] += 0.5;
    off.xy_dot_m_s = [0.0; 2];
    off.zdot_m_s = 0.0;
    off.q = Quat::identity();
    off.omega_rad_s = Vector3::zeros();
    let none = Disturbance::None;
    let fl = fly(
        &ctl,
        &p,
        off,
        &traj,
        1e-3,
        10.0,
        full_pose,
        |d| d.target,
        &none,
    )
    .unwrap();
    eprintln!(
        "SE(3) from 0.5 m off: q_d drift {:.1e}, error after 8 s {:.1e} m",
        fl.qd_drift,
        fl.max_after(8.0)
    );
    assert!(fl.qd_drift < 1e-6, "{:e}", fl.qd_drift);
    assert!(fl.max_after(8.0) < 1e-3);
}

/// The OFB position loop around attitude law `A`, flown on `traj` from rest at `p0`.
fn fly_ofb<A: AttitudeLaw<f64>>(
    attitude: A,
    sense: impl Fn(&PlantState) -> A::Sensed,
    traj: &Trajectory,
    p0: Vector3<f64>,
    t_final: f64,
    dist: Disturbance,
) -> Result<Flight, ControlError>
where
    A::Diag: Copy,
{
    let p = vehicle(true);
    let pp = OfbPositionParams::paper_like(p.mass_kg);
    let ctl = PositionLoop::new(pp, attitude).unwrap();
    let input = |x: &PlantState, r: &FlatSample<f64>| PositionInput {
        p_m: plant_pos(x),
        sensed: sense(x),
        reference: *r,
    };
    fly(
        &ctl,
        &p,
        at_rest(p0),
        traj,
        1e-4,
        t_final,
        input,
        |d| d.target,
        &dist,
    )
}

fn output(x: &PlantState) -> OutputMeasurement<f64> {
    OutputMeasurement { q: x.q, z_m: x.z_m }
}

fn full(x: &PlantState) -> FullStateMeasurement<f64> {
    FullStateMeasurement {
        q: x.q,
        omega_rad_s: x.omega_rad_s,
        z_m: x.z_m,
        zdot_m_s: x.zdot_m_s,
    }
}

fn paper_attitude() -> quadctl_core::ofb::Xian2015Ofb<f64> {
    match law("xian2015-ofb") {
        AnyLaw::Xian2015Ofb(c) => c,
        _ => unreachable!(),
    }
}

fn hover(p: [f64; 3], yaw: f64) -> Trajectory {
    TrajectoryRef::Hover {
        position_m: p,
        yaw_rad: yaw,
    }
    .build("reference")
    .unwrap()
}

#[test]
fn output_feedback_position_loop_flies_each_trajectory() {
    let z1 = Vector3::new(0.0, 0.0, 1.0);
    let step = TrajectoryRef::Step {
        from_m: [0.0, 0.0, 1.0],
        to_m: [2.0, 1.0, 2.0],
        start_s: 1.0,
        duration_s: 3.0,
        from_yaw_rad: 0.0,
        to_yaw_rad: 1.0,
    }
    .build("reference")
    .unwrap();
    let circle = TrajectoryRef::Circle {
        start_m: [0.0, 0.0, 1.0],
        radius_m: 1.5,
        period_s: 8.0,
        ramp_s: 3.0,
        yaw_rad: 0.0,
    }
    .build("reference")
    .unwrap();
    use Disturbance::*;
    // (name, trajectory, start, disturbance, bound on RMS and on max ‖p − p_d‖ over 10–20 s;
    // for the gust, 14–20 s, after it)
    let cases = [
        (
            "hover from 1.2 m off",
            hover([1.0, -0.5, 1.5], 0.5),
            z1,
            None,
            1e-4,
            5e-4,
        ),
        (
            "hover, paper's (92)",
            hover([0.0, 0.0, 1.0], 0.0),
            z1,
            Paper,
            2e-4,
            3e-4,
        ),
        (
            "hover, 2 N gust at 5-7 s",
            hover([0.0, 0.0, 1.0], 0.0),
            z1,
            Gust,
            2e-4,
            4e-4,
        ),
        ("step", step, z1, None, 4e-5, 6e-5),
        ("circle", circle.clone(), z1, None, 1.5e-3, 1.5e-3),
        ("circle, paper's (92)", circle, z1, Paper, 3e-3, 5e-3),
        ("figure-8 1 m/s", figure8(1.0, 3.0), z1, None, 1e-3, 1.2e-3),
        ("figure-8 3 m/s", figure8(3.0, 3.0), z1, None, 5e-3, 7e-3),
        (
            "figure-8 3 m/s, paper's (92)",
            figure8(3.0, 3.0),
            z1,
            Paper,
            1e-2,
            2e-2,
        ),
    ];
    for (name, traj, p0, dist, rms, max) in cases {
        let fl = fly_ofb(paper_attitude(), output, &traj, p0, 20.0, dist).unwrap();
        let t0 = if matches!(dist, Gust) { 14.0 } else { 10.0 };
        let (r, m) = (fl.rms_after(t0), fl.max_after(t0));
        eprintln!(
            "{name}: RMS {r:.3e} m, max {m:.3e} m ({t0}-20 s), max over 0-20 s {:.3e} m, q_d drift {:.1e}",
            fl.max_after(0.0),
            fl.qd_drift
        );
        assert!(r < rms && m < max, "{name}: RMS {r:e}, max {m:e}");
        if matches!(dist, Gust) {
            // The gust is felt (the loop has no integral: its filter's DC gain holds it off).
            let peak = fl.max_after(5.0);
            assert!(peak > 0.05 && peak < 0.3, "gust peak {peak}");
        }
        // (7) integrated with the ω_d handed to the attitude law stays on its q_d.
        assert!(fl.qd_drift < 1e-6, "{name}: q_d drift {:e}", fl.qd_drift);
    }
}

#[test]
fn the_position_loop_composes_with_every_attitude_law() {
    let traj = figure8(1.0, 3.0);
    let z1 = Vector3::new(0.0, 0.0, 1.0);
    let d = Disturbance::Paper;
    let mut res = vec![(
        "xian2015-ofb",
        fly_ofb(paper_attitude(), output, &traj, z1, 20.0, d).unwrap(),
    )];
    for kind in ["pd-fullstate", "geometric-so3", "rise-fullstate"] {
        let fl = match law(kind) {
            AnyLaw::PdFullState(c) => fly_ofb(c, full, &traj, z1, 20.0, d),
            AnyLaw::GeometricSo3(c) => fly_ofb(c, full, &traj, z1, 20.0, d),
            AnyLaw::RiseFullState(c) => fly_ofb(c, full, &traj, z1, 20.0, d),
            _ => unreachable!(),
        };
        res.push((kind, fl.unwrap()));
    }
    for (kind, fl) in &res {
        let (r, m) = (fl.rms_after(10.0), fl.max_after(10.0));
        eprintln!(
            "{kind}: RMS {r:.3e} m, max {m:.3e} m (10-20 s), q_d drift {:.1e}",
            fl.qd_drift
        );
        assert!(r < 4e-3 && m < 6e-3, "{kind}: RMS {r:e}, max {m:e}");
        assert!(fl.qd_drift < 1e-6, "{kind}: {:e}", fl.qd_drift);
    }
}

#[test]
fn sampled_at_1_khz_the_output_feedback_loop_flies_the_figure8() {
    // The flight computer's form: `Sampled` ticks at 1 kHz on the held measurement (position
    // and q only), the plant integrated at 0.1 ms with the command held (zero-order hold).
    let p = vehicle(true);
    let plant = PlantLanes::<f64>::gather(&[&p]);
    for (peak, dist, rms_max) in [
        (1.0, Disturbance::None, 2e-3),
        (3.0, Disturbance::Paper, 2e-2),
    ] {
        let traj = figure8(peak, 3.0);
        let ctl =
            PositionLoop::new(OfbPositionParams::paper_like(p.mass_kg), paper_attitude()).unwrap();
        let mut law = quadctl_core::Sampled::new(ctl);
        let (h, sub) = (1e-4, 10);
        let mut x = at_rest(Vector3::new(0.0, 0.0, 1.0));
        let mut sq = (0.0, 0usize);
        for tick in 0..20_000u64 {
            let t = tick as f64 * 1e-3;
            let r = traj.at(t);
            if t >= 10.0 {
                sq = (sq.0 + (plant_pos(&x) - r.p_m).norm_squared(), sq.1 + 1);
            }
            let input = PositionInput {
                p_m: plant_pos(&x),
                sensed: output(&x),
                reference: r,
            };
            let before = law.state().copied();
            let cmd = law.step(&input, 1e-3).expect("inside the guards").command;
            if let Some(xc) = before {
                // The tick's command is the law's evaluation at the tick's start, bit for bit.
                let c = &law.controller;
                let e = c
                    .eval(&xc, &input, &c.hold(&xc, &c.prepare(&input).unwrap()))
                    .unwrap();
                assert_eq!(e.command.thrust_n.to_bits(), cmd.thrust_n.to_bits());
                assert_eq!(
                    e.command.torque_nm.map(f64::to_bits),
                    cmd.torque_nm.map(f64::to_bits)
                );
            }
            for k in 0..sub {
                let ts = t + k as f64 * h;
                x = rk4_step(&x, h, None, |s, xs: &PlantState| {
                    let (tau, f) = dist.at(s.time(ts, h));
                    Ok::<_, ()>(plant.derivative(xs, &cmd, &tau, f.z))
                })
                .unwrap();
                x.q = x.q.normalized().unwrap();
            }
        }
        let rms = (sq.0 / sq.1 as f64).sqrt();
        eprintln!("sampled 1 kHz, figure-8 {peak} m/s: RMS {rms:.3e} m (10-20 s)");
        assert!(rms < rms_max, "figure-8 {peak} m/s sampled: RMS {rms:e}");
    }
}

fn full_pose(x: &PlantState, r: &FlatSample<f64>) -> Se3Input<f64> {
    Se3Input {
        meas: FullPoseMeasurement {
            q: x.q,
            omega_rad_s: x.omega_rad_s,
            p_m: plant_pos(x),
            v_m_s: Vector3::new(x.xy_dot_m_s[0], x.xy_dot_m_s[1], x.zdot_m_s),
        },
        reference: *r,
    }
}

#[test]
fn the_full_state_baselines_fly_the_figure8_from_rest() {
    // SE(3) (pole placement from m, J) and the PX4-style cascade (PX4's default gains), from
    // rest at the centre, on the drag-carrying plant, without and with the paper's (92).
    let p = vehicle(true);
    let se3 = LeeSe3::new(Se3Params::pole_placement(
        p.mass_kg,
        p.inertia_kg_m2,
        2.0,
        8.0,
    ))
    .unwrap();
    let px4 = Px4Cascade::new(Px4Params::px4_defaults(p.mass_kg, p.inertia_kg_m2)).unwrap();
    let x0 = at_rest(Vector3::new(0.0, 0.0, 1.0));
    use Disturbance::*;
    for (peak, d, se3_max, px4_max) in [
        (1.0, None, 4e-3, 4e-3),
        (3.0, None, 1e-2, 1.2e-2),
        // (92)'s 4 N on z at 1 rad/s is 20 % of the weight: neither has the bandwidth (SE(3) no
        // integral; PX4's default z loop is ≈ 1 rad/s), where the paper's k1z sgn rejects it.
        (1.0, Paper, 0.6, 0.55),
        (3.0, Paper, 0.7, 0.55),
    ] {
        let traj = figure8(peak, 3.0);
        let a = fly(&se3, &p, x0, &traj, 1e-4, 20.0, full_pose, |d| d.target, &d).unwrap();
        let b = fly(&px4, &p, x0, &traj, 1e-4, 20.0, full_pose, |d| d.target, &d).unwrap();
        eprintln!(
            "figure-8 {peak} m/s, {}: SE(3) RMS {:.3e} m max {:.3e} m; PX4-style RMS {:.3e} m max {:.3e} m (10-20 s)",
            if matches!(d, None) {
                "no disturbance"
            } else {
                "(92)"
            },
            a.rms_after(10.0),
            a.max_after(10.0),
            b.rms_after(10.0),
            b.max_after(10.0)
        );
        assert!(a.max_after(10.0) < se3_max && b.max_after(10.0) < px4_max);
        if matches!(d, Paper) {
            // The output-feedback loop rejects (92) where neither full-state baseline does.
            let ofb = fly_ofb(paper_attitude(), output, &traj, x0_p(), 20.0, d).unwrap();
            assert!(ofb.rms_after(10.0) < 0.1 * a.rms_after(10.0).min(b.rms_after(10.0)));
        }
    }
}

fn x0_p() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, 1.0)
}

#[test]
fn the_papers_altitude_gains_on_x_and_y_lose_the_hover() {
    // k1 = 9 N held sign and k2 = 15 on all three axes (the paper's altitude gains): through
    // the attitude loop's lag the lateral loop oscillates and grows until the tilt guard stops
    // it (docs/position-loop.md); the defaults (k2 = 8, boundary layer on x, y) hold it.
    let p = vehicle(true);
    let mut pp = OfbPositionParams::paper_like(p.mass_kg);
    pp.k1_n = Vector3::repeat(9.0);
    pp.k2 = Vector3::repeat(15.0);
    pp.lateral_switch = quadctl_core::Switching::Sign;
    let ctl = PositionLoop::new(pp, paper_attitude()).unwrap();
    let traj = hover([1.0, -0.5, 1.5], 0.0);
    let input = |x: &PlantState, r: &FlatSample<f64>| PositionInput {
        p_m: plant_pos(x),
        sensed: output(x),
        reference: *r,
    };
    let x0 = at_rest(Vector3::new(0.0, 0.0, 1.0));
    let none = Disturbance::None;
    let r = fly(&ctl, &p, x0, &traj, 1e-4, 5.0, input, |d| d.target, &none);
    assert!(
        matches!(r, Err(ControlError::TiltLimit { .. })),
        "{:?}",
        r.err()
    );
}

/// One sampled step of the loop around `attitude` (default gains, margin `margin_deg`) holding
/// a hover at the measured position, the vehicle rolled by `tilt_deg`.
fn tilted_step<A: AttitudeLaw<f64>>(
    attitude: A,
    sense: impl Fn(&PlantState) -> A::Sensed,
    tilt_deg: f64,
    margin_deg: Option<f64>,
) -> Result<(), ControlError> {
    let mut pp = OfbPositionParams::paper_like(2.0);
    if let Some(m) = margin_deg {
        pp.guard_body_tilt_margin_deg = m;
    }
    let mut ctl = quadctl_core::Sampled::new(PositionLoop::new(pp, attitude).unwrap());
    let mut x = at_rest(x0_p());
    x.q = Quat::from_axis_angle(&Vector3::x(), tilt_deg.to_radians());
    let input = PositionInput {
        p_m: plant_pos(&x),
        sensed: sense(&x),
        reference: FlatSample::hover(x0_p(), 0.0),
    };
    ctl.step(&input, 1e-3).map(|_| ())
}

#[test]
fn the_position_loop_guards_the_measured_tilt_not_the_attitude_laws_thrust() {
    // The loop's thrust is u = F·b3, not (67)'s u_eq/(cosθcosφ): the attitude law's tilt guard
    // of (67) (cosθcosφ ≥ 0.1, 84.3°) gives way to the loop's own, at guard_tilt_max_deg +
    // guard_body_tilt_margin_deg = 60° + 15° by default.
    fn check<A: AttitudeLaw<f64>>(kind: &str, a: A, sense: impl Fn(&PlantState) -> A::Sensed) {
        assert_eq!(tilted_step(a, &sense, 70.0, None), Ok(()), "{kind} at 70°");
        for tilt in [80.0, 85.0, 95.0] {
            match tilted_step(a, &sense, tilt, None) {
                Err(
                    e @ ControlError::BodyTilt {
                        tilt_deg,
                        guard_deg,
                        desired_deg,
                    },
                ) => {
                    assert!((tilt_deg - tilt).abs() < 1e-9, "{kind}: {e}");
                    assert!((guard_deg - 75.0).abs() < 1e-9, "{kind}: {e}");
                    assert!(desired_deg.abs() < 1e-6, "{kind}: {e}");
                    let msg = e.to_string();
                    assert!(
                        msg.contains(&format!("measured tilt {tilt:.2}°")) && !msg.contains("(67)"),
                        "{kind}: {msg}"
                    );
                }
                r => panic!("{kind} at {tilt}°: {r:?}"),
            }
        }
        // With a margin of 30° (capped at 90°) 85° flies: no guard of (67) is left inside.
        assert_eq!(tilted_step(a, &sense, 85.0, Some(30.0)), Ok(()), "{kind}");
        assert!(matches!(
            tilted_step(a, &sense, 91.0, Some(30.0)),
            Err(ControlError::BodyTilt { .. })
        ));
    }
    check("xian2015-ofb", paper_attitude(), output);
    for kind in ["pd-fullstate", "geometric-so3", "rise-fullstate"] {
        match law(kind) {
            AnyLaw::PdFullState(c) => check(kind, c, full),
            AnyLaw::GeometricSo3(c) => check(kind, c, full),
            AnyLaw::RiseFullState(c) => check(kind, c, full),
            _ => unreachable!(),
        }
    }
    let mut pp = OfbPositionParams::paper_like(2.0);
    pp.guard_body_tilt_margin_deg = -1.0;
    let e = PositionLoop::new(pp, paper_attitude()).unwrap_err();
    assert_eq!(e.field, "guard_body_tilt_margin_deg");
}
