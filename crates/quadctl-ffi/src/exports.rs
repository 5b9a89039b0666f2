//! The `extern "C"` functions: each generic function of `crate::api` exported twice by hand
//! (`_f32`, `_f64`), since cbindgen reads the source, not macro expansions.

use core::ffi::c_char;

use quadctl_core::baseline::placed;

use crate::api::*;
use crate::params::*;
use quadctl_status::*;

/// The name of a status (`"QUADCTL_ERR_TILT"`), a static NUL-terminated string;
/// `"QUADCTL_UNKNOWN"` for a value that is no status. Takes the integer, so that any value a C
/// caller holds is defined input.
#[unsafe(no_mangle)]
pub extern "C" fn quadctl_status_name(status: u32) -> *const c_char {
    const NAMES: [(quadctl_status, &core::ffi::CStr); 13] = [
        (QUADCTL_OK, c"QUADCTL_OK"),
        (QUADCTL_ERR_NULL, c"QUADCTL_ERR_NULL"),
        (QUADCTL_ERR_NOT_INITIALISED, c"QUADCTL_ERR_NOT_INITIALISED"),
        (QUADCTL_ERR_PARAM, c"QUADCTL_ERR_PARAM"),
        (QUADCTL_ERR_RATES_GIVEN, c"QUADCTL_ERR_RATES_GIVEN"),
        (QUADCTL_ERR_RATES_MISSING, c"QUADCTL_ERR_RATES_MISSING"),
        (QUADCTL_ERR_DT, c"QUADCTL_ERR_DT"),
        (QUADCTL_ERR_NOT_UNIT, c"QUADCTL_ERR_NOT_UNIT"),
        (
            QUADCTL_ERR_INPUT_NON_FINITE,
            c"QUADCTL_ERR_INPUT_NON_FINITE",
        ),
        (
            QUADCTL_ERR_ATTITUDE_BARRIER,
            c"QUADCTL_ERR_ATTITUDE_BARRIER",
        ),
        (QUADCTL_ERR_TILT, c"QUADCTL_ERR_TILT"),
        (QUADCTL_ERR_NON_FINITE, c"QUADCTL_ERR_NON_FINITE"),
        (QUADCTL_ERR_GUARD, c"QUADCTL_ERR_GUARD"),
    ];
    NAMES
        .iter()
        .find(|(s, _)| *s as u32 == status)
        .map_or(c"QUADCTL_UNKNOWN", |(_, n)| n)
        .as_ptr()
}

// ---- float ----

/// The paper's gains (93) with the shipped V̄ (R6), in `float`.
///
/// # Safety
/// `out` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_xian2015_params_paper_f32(
    out: *mut quadctl_xian2015_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { put(out, paper::<f32>) }
}

/// PD gains placed on a vehicle of mass `mass_kg` and inertia `diag(inertia_kg_m2)` (the
/// CLI's rule: critically damped, attitude ω_n = 10 rad/s, altitude 5 rad/s).
///
/// # Safety
/// `inertia_kg_m2` NULL or 3 readable values; `out` NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_pd_params_placed_f32(
    mass_kg: f32,
    inertia_kg_m2: *const f32,
    out: *mut quadctl_pd_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_pd_params::from_core(&placed::pd_for(m, j))
        })
    }
}

/// SO(3) gains placed on a vehicle (see [`quadctl_pd_params_placed_f32`]).
///
/// # Safety
/// As [`quadctl_pd_params_placed_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_so3_params_placed_f32(
    mass_kg: f32,
    inertia_kg_m2: *const f32,
    out: *mut quadctl_so3_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_so3_params::from_core(&placed::geometric_for(m, j))
        })
    }
}

/// RISE gains placed on a vehicle (the paper vehicle's gains, the vehicle's output scales).
///
/// # Safety
/// As [`quadctl_pd_params_placed_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_rise_params_placed_f32(
    mass_kg: f32,
    inertia_kg_m2: *const f32,
    out: *mut quadctl_rise_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_rise_params::from_core(&placed::rise_for(m, j))
        })
    }
}

/// Initialises `ctl` as the paper's output-feedback law. On `QUADCTL_ERR_PARAM` the block
/// holds the reason (`quadctl_error_message_f32`) and refuses to step.
///
/// # Safety
/// `ctl` NULL or valid for writes of a `quadctl_controller_f32`; `params` NULL or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_xian2015_f32(
    ctl: *mut quadctl_controller_f32,
    params: *const quadctl_xian2015_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the PD baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_pd_f32(
    ctl: *mut quadctl_controller_f32,
    params: *const quadctl_pd_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the SO(3) baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_so3_f32(
    ctl: *mut quadctl_controller_f32,
    params: *const quadctl_so3_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the RISE baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_rise_f32(
    ctl: *mut quadctl_controller_f32,
    params: *const quadctl_rise_params<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// One tick of period `dt_s` (s): writes the command to hold until the next tick into `out`.
/// `rates` must be NULL for the output-feedback law and given for the baselines. On an error
/// `out` is not written and the law's state is unchanged. Fixed cost, no allocation.
///
/// # Safety
/// `ctl` NULL or an exclusive pointer to a `quadctl_controller_f32`; the others NULL or valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_step_f32(
    ctl: *mut quadctl_controller_f32,
    y: *const quadctl_output<f32>,
    rates: *const quadctl_rates<f32>,
    reference: *const quadctl_reference<f32>,
    dt_s: f32,
    out: *mut quadctl_command<f32>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { step(ctl, y, rates, reference, dt_s, out) }
}

/// Forgets the law's state: the next tick starts it again from its measurement.
///
/// # Safety
/// `ctl` NULL or an exclusive pointer to a `quadctl_controller_f32`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_reset_f32(ctl: *mut quadctl_controller_f32) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { reset::<f32>(ctl) }
}

/// The last error of `ctl` as text ("no error" if the last call succeeded), written into `buf`
/// (at most `len` bytes, NUL-terminated, truncated if need be). Returns the message's full
/// length (as `snprintf`): a return `>= len` means it was truncated.
///
/// # Safety
/// `ctl` NULL or readable; `buf` NULL or valid for `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_error_message_f32(
    ctl: *const quadctl_controller_f32,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: the caller's contract.
    unsafe { message::<f32>(ctl, buf, len) }
}

// ---- double ----

/// The paper's gains (93) with the shipped V̄ (R6), in `double`.
///
/// # Safety
/// `out` is NULL or valid for writes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_xian2015_params_paper_f64(
    out: *mut quadctl_xian2015_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { put(out, paper::<f64>) }
}

/// PD gains placed on a vehicle (see [`quadctl_pd_params_placed_f32`]).
///
/// # Safety
/// As [`quadctl_pd_params_placed_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_pd_params_placed_f64(
    mass_kg: f64,
    inertia_kg_m2: *const f64,
    out: *mut quadctl_pd_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_pd_params::from_core(&placed::pd_for(m, j))
        })
    }
}

/// SO(3) gains placed on a vehicle.
///
/// # Safety
/// As [`quadctl_pd_params_placed_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_so3_params_placed_f64(
    mass_kg: f64,
    inertia_kg_m2: *const f64,
    out: *mut quadctl_so3_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_so3_params::from_core(&placed::geometric_for(m, j))
        })
    }
}

/// RISE gains placed on a vehicle.
///
/// # Safety
/// As [`quadctl_pd_params_placed_f32`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_rise_params_placed_f64(
    mass_kg: f64,
    inertia_kg_m2: *const f64,
    out: *mut quadctl_rise_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe {
        placement(mass_kg, inertia_kg_m2, out, |m, j| {
            quadctl_rise_params::from_core(&placed::rise_for(m, j))
        })
    }
}

/// Initialises `ctl` as the paper's output-feedback law (see [`quadctl_init_xian2015_f32`]).
///
/// # Safety
/// `ctl` NULL or valid for writes of a `quadctl_controller_f64`; `params` NULL or readable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_xian2015_f64(
    ctl: *mut quadctl_controller_f64,
    params: *const quadctl_xian2015_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the PD baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f64`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_pd_f64(
    ctl: *mut quadctl_controller_f64,
    params: *const quadctl_pd_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the SO(3) baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f64`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_so3_f64(
    ctl: *mut quadctl_controller_f64,
    params: *const quadctl_so3_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// Initialises `ctl` as the RISE baseline.
///
/// # Safety
/// As [`quadctl_init_xian2015_f64`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_init_rise_f64(
    ctl: *mut quadctl_controller_f64,
    params: *const quadctl_rise_params<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { init(ctl, || make(params.as_ref())) }
}

/// One tick (see [`quadctl_step_f32`]).
///
/// # Safety
/// As [`quadctl_step_f32`], for a `quadctl_controller_f64`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_step_f64(
    ctl: *mut quadctl_controller_f64,
    y: *const quadctl_output<f64>,
    rates: *const quadctl_rates<f64>,
    reference: *const quadctl_reference<f64>,
    dt_s: f64,
    out: *mut quadctl_command<f64>,
) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { step(ctl, y, rates, reference, dt_s, out) }
}

/// Forgets the law's state (see [`quadctl_reset_f32`]).
///
/// # Safety
/// `ctl` NULL or an exclusive pointer to a `quadctl_controller_f64`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_reset_f64(ctl: *mut quadctl_controller_f64) -> quadctl_status {
    // SAFETY: the caller's contract.
    unsafe { reset::<f64>(ctl) }
}

/// The last error of `ctl` as text (see [`quadctl_error_message_f32`]).
///
/// # Safety
/// `ctl` NULL or readable; `buf` NULL or valid for `len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn quadctl_error_message_f64(
    ctl: *const quadctl_controller_f64,
    buf: *mut c_char,
    len: usize,
) -> usize {
    // SAFETY: the caller's contract.
    unsafe { message::<f64>(ctl, buf, len) }
}
