//! The one fixed-step RK4 loop of the joint closed loop (errata, "How to integrate"): the
//! lock-step engine of up to 8 runs in SIMD lanes (`batch`; a run alone, `Simulation::run`, is
//! its width 1, so every lane computes what its run computes alone), what a run is and shows its
//! observers (`runner`), and the observers that record a run (`record`).

/// `run_static` (AVX2 where the CPU has it, detected at run time), `run_avx2` and
/// `run_portable_static`, all three the engine's `#[inline(always)] fn run_impl`, compiled for
/// two instruction sets. The results are the same bits either way: AVX2 without FMA fuses or
/// reorders nothing (tested in `tests/it/runner_isa.rs` and `tests/it/batch_engine.rs`).
///
/// They are generic over the observer, and a crate that calls a generic function compiles it
/// again (release builds share no generics): about 1 MB of machine code per lane type and
/// observer. So nothing calls them but [`batch::EngineLane`], once per lane type, with the
/// observers behind `&mut dyn Observer`: the loop is compiled once, here, for every caller —
/// campaigns, `simulate_one`, the CLI, the tests, the Python module. A virtual call per
/// observer and step costs a few ns against the ~100–200 ns of a lane-step (measured in the
/// README's "Speed").
macro_rules! isa_dispatch {
    ($(#[$doc:meta])* ($obs:ty) -> $out:ty) => {
        $(#[$doc])*
        pub(crate) fn run_static<O: Observer>(&self, obs: $obs) -> $out {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked on the line above.
                return unsafe { self.run_avx2(obs) };
            }
            self.run_portable_static(obs)
        }

        /// `run_static` compiled for AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn run_avx2<O: Observer>(&self, obs: $obs) -> $out {
            self.run_impl(obs)
        }

        /// `run_static` for the target's baseline instruction set (SSE2 on x86-64), whatever
        /// the CPU supports; tested to give the same bits as the AVX2 path.
        pub(crate) fn run_portable_static<O: Observer>(&self, obs: $obs) -> $out {
            self.run_impl(obs)
        }
    };
}
pub(crate) use isa_dispatch;

pub mod batch;
pub(crate) mod lane_law;
pub mod progress;
pub mod record;
pub mod runner;
