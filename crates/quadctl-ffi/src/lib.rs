//! # quadctl-ffi: the control laws of quadctl-core for C
//!
//! The paper's output-feedback law (Xian et al. 2015) and the three attitude baselines (PD, Lee's
//! SO(3), RISE), each as a discrete-time controller ([`quadctl_core::Sampled`]: one tick reads
//! the held measurement, returns the command to hold, advances the law's state by one RK4 step),
//! in `float` and in `double`. The header is `include/quadctl.h` (cbindgen); `docs/embedding.md`
//! says how to call it from a flight stack.
//!
//! * **Storage is the caller's.** A `quadctl_controller_f32` (or `_f64`) is a fixed-size,
//!   8-byte-aligned block the caller declares (a `static`, a member of its module's struct);
//!   `quadctl_init_*` writes a controller into it. Nothing allocates: the crate is `no_std`
//!   without `alloc`.
//! * **Errors are status codes** ([`quadctl_status`]), with [`quadctl_status_name`] and a
//!   message of the last error of a controller ([`quadctl_error_message_f32`]) naming the guard
//!   and its numbers. On an error `out` is not written and the law's state is unchanged.
//! * **Types carry meaning.** Every law gets the measured attitude and altitude
//!   ([`quadctl_output`]); only the full-state baselines get rates ([`quadctl_rates`]): the
//!   output-feedback law refuses them (`QUADCTL_ERR_RATES_GIVEN`), as it measures no velocity.
//! * Conventions of quadctl-core: quaternions scalar first `[q0, q1, q2, q3]`, `R(q)` of (3)
//!   maps world to body; body rates in rad/s; z up, m; thrust along body z in N; torque in
//!   body axes in N·m.
//!
//! The `step` path of the `float` build contains no double-precision helper and no reachable
//! panic (checked on the Cortex-M4F build: `embedded/qemu-m4`, `scripts/embedded.sh`).
//!
//! From Rust, as C calls it (`examples/c/fly.c` is the C version):
//!
//! ```
//! use quadctl_ffi::*;
//! use std::mem::MaybeUninit;
//!
//! let mut ctl = quadctl_controller_f32 { opaque: [0; QUADCTL_CONTROLLER_F32_WORDS] };
//! let mut p = MaybeUninit::uninit();
//! unsafe {
//!     assert_eq!(quadctl_xian2015_params_paper_f32(p.as_mut_ptr()), quadctl_status::QUADCTL_OK);
//!     assert_eq!(quadctl_init_xian2015_f32(&mut ctl, p.as_ptr()), quadctl_status::QUADCTL_OK);
//! }
//! let y = quadctl_output { q: [1.0, 0.0, 0.0, 0.0], z_m: 0.5 };
//! let r = quadctl_reference {
//!     q_d: [1.0, 0.0, 0.0, 0.0],
//!     omega_d_rad_s: [0.0; 3],
//!     omega_d_dot_rad_s2: [0.0; 3],
//!     z_d_m: 1.0,
//!     zdot_d_m_s: 0.0,
//!     zddot_d_m_s2: 0.0,
//! };
//! let mut cmd = quadctl_command { thrust_n: 0.0, torque_nm: [0.0; 3] };
//! let no_rates = std::ptr::null(); // the output-feedback law measures no velocity
//! let s = unsafe { quadctl_step_f32(&mut ctl, &y, no_rates, &r, 2e-3, &mut cmd) };
//! assert_eq!(s, quadctl_status::QUADCTL_OK);
//! assert!(cmd.thrust_n > 0.0); // 0.5 m below the set point: thrust up
//! ```
#![no_std]
#![allow(non_camel_case_types)]
#![warn(missing_docs)]

// The host builds (staticlib, cdylib, tests) take std's panic handler.
#[cfg(not(target_os = "none"))]
extern crate std;

/// On an MCU the static library brings its own handler, since C cannot provide one (a Rust
/// firmware that links this crate uses it too). No panic is reachable from the API (the probe
/// of `embedded/qemu-m4` with feature `law-capi` has no panic code in its image), so this is
/// dead code kept for the linker; were it ever reached it would stop here, for the flight
/// computer's watchdog.
#[cfg(target_os = "none")]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {
        core::hint::spin_loop();
    }
}

mod api;
mod exports;
mod params;

pub use api::*;
pub use exports::*;
pub use params::*;
