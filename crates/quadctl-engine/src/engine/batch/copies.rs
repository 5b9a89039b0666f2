//! The instantiation budget: which copies of the lock-step loop are compiled (lane type ×
//! instruction set; the law behind `dyn`), each a function of its own module so that they build
//! in parallel.

use quadctl_core::scalar::{F64x4, Lane};

use super::{AnyEngineLaw, Batch, LawLanes, LawRun};
use crate::runner::{Observer, RunOutcome};

/// The lane types of the engine: `f64`, `f32` (width 1), [`F64x4`] and `F32x8`, and what is
/// compiled for each: the instantiation budget of the engine's loop. The loop (`Batch::fly`,
/// always inlined) is compiled in this crate only, for observers behind `&mut dyn Observer`
/// ([`Batch::run`] from any crate calls that copy: a generic function would be compiled again in
/// each crate that calls it) and the law behind `&mut dyn LawRun` (`law_run`), into one
/// function per lane type and instruction set, each in a module of its own, so that the
/// compiler's code-generation units, which are made per module, build them in parallel:
///
/// - the SIMD lanes ([`F64x4`], `F32x8`) and a run alone in `f64` also for AVX2, chosen at run
///   time where the CPU has it (the same bits: AVX2 without FMA fuses or reorders nothing;
///   `tests/it/runner_isa.rs`); measured to pay: 1.3–1.5× for the lanes, and `run xian2015`
///   1100 against 1280 ns/step for a run alone (README "Speed"); a run alone in `f32` (the
///   `--precision f32 --engine scalar` check) only for the target's baseline (SSE2 on x86-64);
/// - the loop: 7 copies (f64 + AVX2, F64x4 + AVX2, f32, F32x8 + AVX2);
/// - each law (the 4 attitude laws of the registry, `quadctl_core::for_each_law!`, and
///   `PoseLaw`, one kernel type for every full-pose law) at each lane type: its `LawRun`
///   (called once per tick, or per stage when continuous, and per lane for the views), whose
///   tick and stage are one function per instruction set (`law_call`: the kernel inlined
///   there, the AVX2 one called from the loop's AVX2 copy);
/// - the full-pose kernels' calls (`lane_law::outlined`): one function per kernel, lane type and
///   instruction set, the AVX2 one run while the loop's AVX2 copy flies;
/// - the sampled loop's plant step: one function per lane type and instruction set
///   (`Lanes::plant_step`), as the loop is.
pub trait EngineLane: Lane {
    /// The loop over `b`'s lanes (`portable`: never the AVX2 copy).
    #[doc(hidden)]
    fn run_dyn(b: &Batch<Self>, obs: &mut [&mut dyn Observer], portable: bool) -> Vec<RunOutcome>;
}

/// A lane type's copies of the loop: a module holding `fly`, the baseline copy, and with
/// `[avx2]` an AVX2 copy chosen at run time.
macro_rules! loop_copies {
    ($m:ident, $t:ty, [avx2]) => {
        pub(crate) mod $m {
            use super::*;
            pub(crate) fn fly(
                b: &Batch<$t>,
                law: &mut dyn LawRun<$t>,
                obs: &mut [&mut dyn Observer],
                portable: bool,
            ) -> Vec<RunOutcome> {
                #[cfg(target_arch = "x86_64")]
                if !portable && std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked on the line above.
                    return unsafe { fly_avx2(b, law, obs) };
                }
                b.fly::<false, _>(law, obs)
            }

            /// The loop compiled for AVX2.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            fn fly_avx2(
                b: &Batch<$t>,
                law: &mut dyn LawRun<$t>,
                obs: &mut [&mut dyn Observer],
            ) -> Vec<RunOutcome> {
                // SAFETY: this copy runs only where the CPU has AVX2 (`fly` checks).
                let _pose = unsafe { crate::lane_law::outlined::Avx2::enable() };
                b.fly::<true, _>(law, obs)
            }
        }
    };
    ($m:ident, $t:ty, []) => {
        pub(crate) mod $m {
            use super::*;
            pub(crate) fn fly(
                b: &Batch<$t>,
                law: &mut dyn LawRun<$t>,
                obs: &mut [&mut dyn Observer],
                _portable: bool,
            ) -> Vec<RunOutcome> {
                b.fly::<false, _>(law, obs)
            }
        }
    };
}

/// A lane type's [`EngineLane`]: its copies of the loop (with (`[avx2]`) or without (`[]`)
/// AVX2), flying the batch's law behind `dyn` ([`LawLanes`] of each attitude law of the
/// registry, and of `PoseLaw`, the full-pose laws').
macro_rules! engine_lane {
    (
        [$m:ident: $t:ty, $isa:tt]
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        $poses:tt
    ) => {
        loop_copies!($m, $t, $isa);
        impl EngineLane for $t {
            fn run_dyn(
                b: &Batch<Self>,
                obs: &mut [&mut dyn Observer],
                portable: bool,
            ) -> Vec<RunOutcome> {
                match &b.law {
                    $(AnyEngineLaw::$v(l) => $m::fly(b, &mut LawLanes::new(l), obs, portable),)*
                    AnyEngineLaw::Pose(l) => $m::fly(b, &mut LawLanes::new(l), obs, portable),
                }
            }
        }
    };
}
quadctl_core::for_each_law!(engine_lane! lanes_f64: f64, [avx2]);
quadctl_core::for_each_law!(engine_lane! lanes_f32: f32, []);
quadctl_core::for_each_law!(engine_lane! lanes_f64x4: F64x4, [avx2]);
quadctl_core::for_each_law!(engine_lane! lanes_f32x8: quadctl_core::scalar::F32x8, [avx2]);
