//! One law's tick and nothing else, for the size table and the panic check (docs/embedding.md).
//! Built once per law (`--features law-ofb`, `law-pd`, `law-so3`, `law-rise`; none: the empty
//! baseline the sizes are taken against). The panic handler calls a function that exists
//! writes `PANIC_REACHED`: the linker keeps only what the entry point reaches (`--gc-sections`,
//! fat LTO), so if that static is absent from the image's symbols no panic path is reachable
//! from the law's construction or its tick (`scripts/embedded.sh` checks it with llvm-nm, with
//! `panic_fmt` and the handler's `rust_begin_unwind`). With `law-capi` the probe ticks the paper's
//! law through the C API (`quadctl_init_xian2015_f32`, `quadctl_step_f32`) and the handler is
//! the C library's own.
#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(not(target_os = "none"))]
fn main() {}

#[cfg(target_os = "none")]
mod mcu {
    use core::hint::black_box;
    use core::ptr::{addr_of, addr_of_mut, read_volatile, write_volatile};
    #[allow(unused_imports)]
    use quadctl_core::Sampled;
    #[allow(unused_imports)]
    use quadctl_core::baseline::placed;
    #[allow(unused_imports)]
    use quadctl_core::nalgebra::Vector3;
    #[allow(unused_imports)]
    use quadctl_qemu_m4::*;

    static mut RECORD: [f32; COLS] = [0.0; COLS];
    static mut RATES: [f32; 4] = [0.0; 4];
    static mut OUT: [u32; 5] = [0; 5];

    #[allow(dead_code)]
    fn emit(r: Result<[u32; 4], u32>) {
        let o = match r {
            Ok(b) => [b[0], b[1], b[2], b[3], 0],
            Err(code) => [0, 0, 0, 0, code],
        };
        // SAFETY: single-threaded, no references to OUT.
        unsafe { write_volatile(addr_of_mut!(OUT), o) };
    }

    #[allow(dead_code)]
    fn inputs() -> ([f32; COLS], Vector3<f32>, f32) {
        // SAFETY: as above.
        let (r, w) = unsafe {
            (
                read_volatile(addr_of!(RECORD)),
                read_volatile(addr_of!(RATES)),
            )
        };
        (r, Vector3::new(w[0], w[1], w[2]), w[3])
    }

    #[allow(unused_macros)]
    macro_rules! fly {
        ($make:expr, $input:expr) => {{
            let mut ctl = match $make {
                Ok(law) => Sampled::new(law),
                Err(_) => halt(),
            };
            loop {
                let (r, w, zdot) = inputs();
                let _ = (&w, &zdot);
                let input = $input(&r, w, zdot);
                emit(
                    ctl.step(&input, black_box(DT_S))
                        .map(|t| bits(&t.command))
                        .map_err(|e| error_code(&e)),
                );
            }
        }};
    }

    #[cortex_m_rt::entry]
    fn main() -> ! {
        #[cfg(feature = "law-ofb")]
        fly!(ofb(), |r: &[f32; COLS], _, _| ofb_input(r));
        #[cfg(feature = "law-pd")]
        fly!(placed_law(placed::pd_for), full_input);
        #[cfg(feature = "law-so3")]
        fly!(placed_law(placed::geometric_for), full_input);
        #[cfg(feature = "law-rise")]
        fly!(placed_law(placed::rise_for), full_input);
        #[cfg(feature = "law-capi")]
        capi();
        #[allow(unreachable_code)]
        loop {
            emit(Ok(black_box([0; 4])));
        }
    }

    /// The C API's float path: the paper's law initialised and ticked through
    /// `quadctl_init_xian2015_f32` / `quadctl_step_f32`, as a C firmware calls them.
    #[cfg(feature = "law-capi")]
    fn capi() -> ! {
        use quadctl_ffi::*;
        static mut CTL: quadctl_controller_f32 = quadctl_controller_f32 {
            opaque: [0; QUADCTL_CONTROLLER_F32_WORDS],
        };
        let ctl = addr_of_mut!(CTL);
        let mut p = core::mem::MaybeUninit::uninit();
        // SAFETY: valid pointers; single-threaded.
        unsafe {
            quadctl_xian2015_params_paper_f32(p.as_mut_ptr());
            quadctl_init_xian2015_f32(ctl, p.as_ptr());
        }
        loop {
            let (r, _, _) = inputs();
            let y = quadctl_output {
                q: [r[0], r[1], r[2], r[3]],
                z_m: r[4],
            };
            let reference = quadctl_reference {
                q_d: [r[5], r[6], r[7], r[8]],
                omega_d_rad_s: [r[9], r[10], r[11]],
                omega_d_dot_rad_s2: [r[12], r[13], r[14]],
                z_d_m: r[15],
                zdot_d_m_s: 0.0,
                zddot_d_m_s2: 0.0,
            };
            let mut cmd = quadctl_command {
                thrust_n: 0.0,
                torque_nm: [0.0; 3],
            };
            // SAFETY: valid pointers; single-threaded.
            let s =
                unsafe { quadctl_step_f32(ctl, &y, core::ptr::null(), &reference, DT_S, &mut cmd) };
            let b = [
                cmd.thrust_n,
                cmd.torque_nm[0],
                cmd.torque_nm[1],
                cmd.torque_nm[2],
            ];
            emit(match s {
                quadctl_status::QUADCTL_OK => Ok(b.map(f32::to_bits)),
                e => Err(e as u32),
            });
        }
    }

    #[cfg(not(feature = "law-capi"))]
    static mut PANIC_REACHED: u32 = 0;

    #[cfg(not(feature = "law-capi"))]
    #[panic_handler]
    fn panic(_: &core::panic::PanicInfo) -> ! {
        // SAFETY: single-threaded.
        unsafe { write_volatile(addr_of_mut!(PANIC_REACHED), 0xDEAD) };
        halt()
    }

    #[cfg_attr(feature = "law-capi", allow(dead_code))]
    fn halt() -> ! {
        loop {
            cortex_m::asm::wfi();
        }
    }
}
