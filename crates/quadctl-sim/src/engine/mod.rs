//! The one fixed-step RK4 loop of the joint closed loop (errata, "How to integrate"): the
//! lock-step engine of up to 8 runs in SIMD lanes (`batch`; a run alone, `Simulation::run`, is
//! its width 1, so every lane computes what its run computes alone), what a run is and shows its
//! observers (`runner`), and the observers that record a run (`record`).

/// `run` (AVX2 where the CPU has it, detected at run time), `run_avx2` and `run_portable`, all
/// three the engine's `#[inline(always)] fn run_impl`, compiled for two instruction sets. The
/// results are the same bits either way: AVX2 without FMA fuses or reorders nothing (tested in
/// `tests/runner_isa.rs` and `tests/batch_engine.rs`).
macro_rules! isa_dispatch {
    ($(#[$doc:meta])* ($obs:ty) -> $out:ty) => {
        $(#[$doc])*
        pub fn run<O: Observer>(&self, obs: $obs) -> $out {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU supports AVX2, checked on the line above.
                return unsafe { self.run_avx2(obs) };
            }
            self.run_portable(obs)
        }

        /// `run` compiled for AVX2.
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        fn run_avx2<O: Observer>(&self, obs: $obs) -> $out {
            self.run_impl(obs)
        }

        /// `run` for the target's baseline instruction set (SSE2 on x86-64), whatever the
        /// CPU supports; tested to give the same bits as the AVX2 path.
        pub fn run_portable<O: Observer>(&self, obs: $obs) -> $out {
            self.run_impl(obs)
        }
    };
}
pub(crate) use isa_dispatch;

pub mod batch;
pub(crate) mod lane_law;
pub mod record;
pub mod runner;
