//! What the replay and the probes share, for the MCU and the host alike: the recorded inputs,
//! the laws' params (the `xian2015-realistic` preset's `[controller]` for the paper's law) and the
//! per-tick output format.
#![no_std]

use quadctl_core::baseline::placed;
use quadctl_core::baseline::{FullReference, FullStateInput};
use quadctl_core::measurement::Measurement;
use quadctl_core::nalgebra::{SMatrix, Vector3};
use quadctl_core::ofb::{
    AttitudeFilterInit, Guards, NN_HIDDEN, NN_INPUTS, OfbInput, TrackingReference,
    XIAN2015_VBAR_F32, Xian2015Ofb, Xian2015Params,
};
use quadctl_core::registry::LawParams;
use quadctl_core::{Command, ControlError, Controller, Quat, Switching};

/// The controller period: the preset's 500 Hz.
pub const DT_S: f32 = 2e-3;
/// Values per recorded tick: q (4), z, q_d (4), ω_d (3), ω̇_d (3), z_d.
pub const COLS: usize = 16;

static INPUTS: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/inputs.bin"));

fn f32_at(bytes: &[u8], i: usize) -> f32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[4 * i..4 * i + 4]);
    f32::from_le_bytes(b)
}

/// Number of recorded ticks.
pub fn ticks() -> usize {
    INPUTS.len() / (4 * COLS)
}

/// The recorded values of tick `k`.
pub fn record(k: usize) -> [f32; COLS] {
    core::array::from_fn(|i| f32_at(INPUTS, k * COLS + i))
}

/// The canonical measurement of a record (`quadctl_core::measurement`): `q` and `z` recorded,
/// ω and `ż` as given (NaN for the output-feedback law, which cannot read them), the horizontal
/// position and velocity NaN (no law here reads them).
fn measurement(r: &[f32; COLS], omega: Vector3<f32>, zdot: f32) -> Measurement<f32> {
    Measurement::attitude_altitude(Quat::new(r[0], r[1], r[2], r[3]), omega, r[4], zdot)
}

/// The reference of a record.
fn reference(r: &[f32; COLS]) -> TrackingReference<f32> {
    TrackingReference {
        q_d: Quat::new(r[5], r[6], r[7], r[8]),
        omega_d_rad_s: Vector3::new(r[9], r[10], r[11]),
        omega_d_dot_rad_s2: Vector3::new(r[12], r[13], r[14]),
        z_d_m: r[15],
    }
}

/// The output-feedback law's input of a record: attitude and altitude only.
pub fn ofb_input(r: &[f32; COLS]) -> OfbInput<f32> {
    OfbInput::new(
        &measurement(r, Vector3::repeat(f32::NAN), f32::NAN),
        reference(r),
    )
}

/// A full-state law's input of a record, with rates supplied by the caller.
pub fn full_input(r: &[f32; COLS], omega: Vector3<f32>, zdot: f32) -> FullStateInput<f32> {
    let t = reference(r);
    FullStateInput::new(
        &measurement(r, omega, zdot),
        FullReference {
            q_d: t.q_d,
            omega_d_rad_s: t.omega_d_rad_s,
            omega_d_dot_rad_s2: t.omega_d_dot_rad_s2,
            z_d_m: t.z_d_m,
            zdot_d_m_s: 0.0,
            zddot_d_m_s2: 0.0,
        },
    )
}

/// The paper's V̄ (presets/data/xian2015_vbar.csv, row i = NN input i), rounded to f32.
pub fn vbar() -> SMatrix<f32, NN_INPUTS, NN_HIDDEN> {
    SMatrix::from_fn(|i, k| XIAN2015_VBAR_F32[i][k])
}

/// The `xian2015-realistic` preset's `[controller]`: (93) with K1 = 1, k1z = 9, m̂g feed-forward,
/// the filter started at r_f = 0 and tanh boundary layers.
pub fn ofb_params() -> Xian2015Params<f32> {
    let mut p = Xian2015Params::paper(vbar());
    p.k1 = Vector3::repeat(1.0);
    p.k1z_n = 9.0;
    p.gravity_ff_n = (2.0f64 * 9.81) as f32;
    p.attitude_filter_init = AttitudeFilterInit::RfZero;
    p.attitude_switch = Switching::Tanh { phi: 0.01 };
    p.altitude_switch = Switching::Tanh { phi: 0.05 };
    p.guards = Guards::default();
    p
}

/// The paper's vehicle (86): J (kg·m²) and m (kg), on which the baselines are placed.
const J: [f32; 3] = [1.25, 1.25, 2.5];
const M: f32 = 2.0;

/// The paper's law.
pub fn ofb() -> Result<Xian2015Ofb<f32>, quadctl_core::ParamError> {
    Xian2015Ofb::new(ofb_params())
}

/// A baseline's params placed on the paper's vehicle by the CLI's rule (a `placed::*_for`), and
/// its law (the params validated).
pub fn placed_law<P: LawParams<f32>>(
    place: fn(f32, [f32; 3]) -> P,
) -> Result<P::Law, quadctl_core::ParamError> {
    place(M, J).build()
}

/// What is done with each full-state baseline ([`each_baseline`]).
pub trait Baselines {
    /// `law`: the baseline of `kind`, placed on the paper's vehicle.
    fn law<C: Controller<f32, Input = FullStateInput<f32>> + Copy>(
        &mut self,
        kind: &str,
        law: Result<C, quadctl_core::ParamError>,
    );
}

/// [`each_baseline`] from the registry's full-state attitude laws.
macro_rules! each_baseline {
    (
        []
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $pv:ident,
            $cv:ident, [$($place:ident)?], $sum:literal)),*]
        $pose:tt
    ) => {
        /// `f.law(kind, law)` for each full-state baseline of the registry
        /// (`quadctl_core::for_each_law!`), in table order, placed on the paper's vehicle.
        pub fn each_baseline(f: &mut impl Baselines) {
            $(each_baseline!(@ $class, f, $kind, [$($place)?]);)*
        }
    };
    (@ ofb, $f:ident, $kind:literal, []) => {};
    (@ $class:ident, $f:ident, $kind:literal, [$place:ident]) => {
        $f.law($kind, placed_law(placed::$place));
    };
}
quadctl_core::for_each_law!(each_baseline!);

/// A small number naming an error (printed by the replay instead of the message).
pub fn error_code(e: &ControlError) -> u32 {
    match e {
        ControlError::NonFinite { .. } => 1,
        _ => 2,
    }
}

/// The bits of a command, in the order printed: u, τ1, τ2, τ3.
pub fn bits(c: &Command<f32>) -> [u32; 4] {
    [
        c.thrust_n.to_bits(),
        c.torque_nm.x.to_bits(),
        c.torque_nm.y.to_bits(),
        c.torque_nm.z.to_bits(),
    ]
}

/// One output line: tick index and the command's bits in hex (no float formatting: the same
/// text on every target, and no float-to-decimal code on the MCU).
pub fn line(k: usize, c: &Command<f32>, out: &mut impl core::fmt::Write) -> core::fmt::Result {
    let b = bits(c);
    writeln!(
        out,
        "{k} {:08x} {:08x} {:08x} {:08x}",
        b[0], b[1], b[2], b[3]
    )
}
