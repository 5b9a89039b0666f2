//! Replays the recorded inputs through the paper's sampled law (f32) and prints each tick's
//! command as bits; lines starting with `#` are measurements (sizes, stack, instructions). Built
//! for the MCU (run under QEMU, semihosting) and for the host (stdout): CI compares the command
//! lines of the two, and of the C API's host replay, byte for byte.
#![cfg_attr(target_os = "none", no_std, no_main)]

use quadctl_core::Sampled;
use quadctl_qemu_m4::{DT_S, error_code, line, ofb, ofb_input, record, ticks};

/// What a run prints to; the MCU's goes through semihosting.
trait Out: core::fmt::Write {}
impl<W: core::fmt::Write> Out for W {}

/// The replay, common to both builds: `Err` if the law refuses its params or a tick.
fn replay(out: &mut impl Out, mut cmds: impl FnMut(usize, [u32; 4])) -> Result<(), u32> {
    let mut ctl = Sampled::new(ofb().map_err(|_| 100u32)?);
    for k in 0..ticks() {
        let t = ctl
            .step(&ofb_input(&record(k)), DT_S)
            .map_err(|e| error_code(&e))?;
        cmds(k, quadctl_qemu_m4::bits(&t.command));
        line(k, &t.command, out).map_err(|_| 101u32)?;
    }
    Ok(())
}

#[cfg(not(target_os = "none"))]
fn main() {
    struct Stdout(String);
    impl core::fmt::Write for Stdout {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            self.0.push_str(s);
            Ok(())
        }
    }
    let mut out = Stdout(String::new());
    let r = replay(&mut out, |_, _| {});
    print!("{}", out.0);
    if let Err(code) = r {
        eprintln!("replay failed: code {code}");
        std::process::exit(1);
    }
}

#[cfg(target_os = "none")]
mod mcu {
    use super::*;
    use core::fmt::Write;
    use core::hint::black_box;
    use core::ptr::{read_volatile, write_volatile};
    use cortex_m::peripheral::{SYST, syst::SystClkSource};
    use cortex_m_rt::entry;
    use cortex_m_semihosting::{debug, hio};
    use quadctl_core::Controller;
    use quadctl_core::baseline::FullStateInput;
    use quadctl_core::nalgebra::Vector3;
    use quadctl_qemu_m4::{Baselines, COLS, each_baseline, full_input};

    /// The semihosting console (one host call per write).
    struct Console(hio::HostStream);
    impl Write for Console {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            self.0.write_all(s.as_bytes()).map_err(|_| core::fmt::Error)
        }
    }

    const PAINT: u32 = 0x5EED_C0DE;
    const PAINT_BYTES: usize = 64 * 1024;

    /// Stack high-water mark of `f` (bytes below this function's stack pointer): paints the
    /// unused stack below the stack pointer, runs `f`, and finds the lowest word overwritten.
    /// `f` is called through an opaque `dyn` pointer, so none of it is inlined into this frame
    /// (whose locals lie above the stack pointer read here and would go uncounted).
    #[inline(never)]
    fn stack_high_water(mut f: impl FnMut()) -> usize {
        let f: &mut dyn FnMut() = black_box(&mut f);
        let sp = cortex_m::register::msp::read() as usize;
        let bottom = sp - PAINT_BYTES;
        let mut a = bottom;
        while a < sp {
            // SAFETY: RAM below the stack pointer holds nothing (no interrupts are enabled).
            unsafe { write_volatile(a as *mut u32, PAINT) };
            a += 4;
        }
        f();
        let mut a = bottom;
        // SAFETY: as above, reads of the painted range.
        while a < sp && unsafe { read_volatile(a as *const u32) } == PAINT {
            a += 4;
        }
        sp - a
    }

    /// SysTick as a down-counter over 24 bits at the board's 25 MHz; under `-icount shift=0`
    /// one virtual nanosecond is one guest instruction, so a count is 40 instructions
    /// (checked against a loop of known length, `calibrate`).
    fn systick(syst: &mut SYST) {
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(0x00FF_FFFF);
        syst.clear_current();
        syst.enable_counter();
    }

    fn elapsed(start: u32) -> u32 {
        start.wrapping_sub(SYST::get_current()) & 0x00FF_FFFF
    }

    /// SysTick counts over `n` iterations of a two-instruction loop (`subs`, `bne`).
    fn calibrate(n: u32) -> u32 {
        let t0 = SYST::get_current();
        // SAFETY: a register-only countdown loop.
        unsafe {
            core::arch::asm!("1:", "subs {0}, #1", "bne 1b", inout(reg) n => _, options(nomem, nostack));
        }
        elapsed(t0)
    }

    static mut CMDS: [[u32; 4]; 1024] = [[0; 4]; 1024];

    /// One law's numbers: size of its sampled controller, stack high-water mark of its first
    /// and a later tick, and SysTick counts over its ticks on the recording (each tick's command
    /// bits stored through `keep`).
    fn measure<C: Controller<f32> + Copy>(
        con: &mut Console,
        name: &str,
        law: C,
        input: impl Fn(&[f32; COLS]) -> C::Input,
        mut keep: impl FnMut(usize, [u32; 4]),
    ) -> Result<(), (usize, u32)> {
        let mut ctl = Sampled::new(law);
        let (i0, i1) = (input(&record(0)), input(&record(1)));
        let first = stack_high_water(|| {
            let _ = black_box(ctl.step(black_box(&i0), DT_S));
        });
        let later = stack_high_water(|| {
            let _ = black_box(ctl.step(black_box(&i1), DT_S));
        });
        let n = ticks().min(1024);
        let mut ctl = Sampled::new(law);
        let t0 = SYST::get_current();
        for k in 0..n {
            match ctl.step(&input(&record(k)), DT_S) {
                Ok(t) => keep(k, quadctl_qemu_m4::bits(&t.command)),
                Err(e) => return Err((k, error_code(&e))),
            }
        }
        let counts = elapsed(t0);
        let _ = writeln!(
            con,
            "# {name}: size_of Sampled {} B (state {} B); stack first tick {first} B, later {later} B; systick counts for {n} ticks {counts}",
            core::mem::size_of::<Sampled<f32, C>>(),
            core::mem::size_of::<Option<C::State>>(),
        );
        Ok(())
    }

    #[entry]
    fn main() -> ! {
        let mut con = Console(hio::hstdout().unwrap_or_else(|_| stop()));
        let mut p = cortex_m::Peripherals::take().unwrap_or_else(|| stop());
        systick(&mut p.SYST);

        let cal_n = 1_000_000u32;
        let cal = calibrate(cal_n);
        let _ = writeln!(
            con,
            "# systick counts for {} instructions: {cal}",
            2 * cal_n
        );

        // The painting's own check: a function whose frame holds a 1000-byte array.
        let probe = stack_high_water(|| {
            let a = black_box([7u8; 1000]);
            black_box(&a);
        });
        let _ = writeln!(
            con,
            "# stack calibration: a 1000-byte local array: {probe} B"
        );

        // What the timed loops spend besides the tick (decoding a record, storing the bits),
        // subtracted in the table (scripts/embedded.sh).
        let n = ticks().min(1024);
        let t0 = SYST::get_current();
        for k in 0..n {
            let input = black_box(ofb_input(&record(k)));
            let b = [input.meas.z_m.to_bits(), 0, 0, k as u32];
            // SAFETY: single-threaded; no other reference to CMDS exists.
            unsafe { (*core::ptr::addr_of_mut!(CMDS))[k] = black_box(b) };
        }
        let _ = writeln!(
            con,
            "# loop overhead: systick counts for {n} ticks {}",
            elapsed(t0)
        );

        // SAFETY (all CMDS accesses): single-threaded; no other reference to CMDS exists.
        let store = |k: usize, b| unsafe { (*core::ptr::addr_of_mut!(CMDS))[k] = b };
        let mut failed = None;
        let law = ofb().unwrap_or_else(|_| stop());
        if let Err(f) = measure(&mut con, "xian2015-ofb", law, ofb_input, store) {
            failed = Some(f);
        }
        // The full-state baselines on the same recording, given ω = ω_d and ż = 0 (they are
        // timed and sized here; the replay compares the paper's law).
        struct Probe<'a>(&'a mut Console);
        impl Baselines for Probe<'_> {
            fn law<C: Controller<f32, Input = FullStateInput<f32>> + Copy>(
                &mut self,
                kind: &str,
                law: Result<C, quadctl_core::ParamError>,
            ) {
                let rates = |r: &[f32; COLS]| full_input(r, Vector3::new(r[9], r[10], r[11]), 0.0);
                let law = law.unwrap_or_else(|_| stop());
                if let Err(f) = measure(self.0, kind, law, rates, |_, _| {}) {
                    let _ = writeln!(self.0, "# baseline failed at tick {} (code {})", f.0, f.1);
                }
            }
        }
        each_baseline(&mut Probe(&mut con));

        let n = ticks().min(1024);
        let r = replay(&mut con, |k, b| {
            let stored = unsafe { (*core::ptr::addr_of!(CMDS))[k.min(1023)] };
            if k < n && stored != b && failed.is_none() {
                failed = Some((k, 200));
            }
        });
        match (r, failed) {
            (Ok(()), None) => debug::exit(debug::EXIT_SUCCESS),
            (r, f) => {
                let _ = writeln!(con, "# FAILED: {r:?} {f:?}");
                stop()
            }
        }
        loop {
            cortex_m::asm::wfi();
        }
    }

    /// Ends the emulation with a failure status (semihosting), and idles if that returns.
    fn stop() -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::wfi();
        }
    }

    #[panic_handler]
    fn panic(info: &core::panic::PanicInfo) -> ! {
        if let Ok(h) = hio::hstdout() {
            let _ = writeln!(Console(h), "# PANIC: {info}");
        }
        stop()
    }
}
