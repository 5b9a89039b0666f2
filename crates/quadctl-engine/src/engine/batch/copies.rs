//! The instantiation budget: which copies of the lock-step loop are compiled (lane type × law ×
//! instruction set), each a function of its own module so that they build in parallel.

use quadctl_core::scalar::{F64x4, Lane};

use super::{AnyEngineLaw, Batch};
use crate::lane_law::Elem;
use crate::lane_law::{OfbLaw, PoseLaw, RiseLaw, StatelessBaseline, engine_law};
use crate::runner::{Observer, RunOutcome};

/// The lane types of the engine: `f64`, `f32` (width 1), [`F64x4`] and `F32x8`, and what is
/// compiled for each: the instantiation budget of the engine's loop. The loop (`Batch::fly`,
/// always inlined) is compiled in this crate only, for observers behind `&mut dyn Observer`
/// ([`Batch::run`] from any crate calls that copy: a generic function would be compiled again in
/// each crate that calls it), into one function per lane type, law of `AnyEngineLaw` and instruction
/// set, each in a module of its own, so that the compiler's code-generation units, which are
/// made per module, build them in parallel:
///
/// - the SIMD lanes ([`F64x4`], `F32x8`) and a run alone in `f64` also for AVX2, chosen at run
///   time where the CPU has it (the same bits: AVX2 without FMA fuses or reorders nothing;
///   `tests/it/runner_isa.rs`); measured to pay: 1.3–1.5× for the lanes, and `run xian2015`
///   1100 against 1280 ns/step for a run alone (README "Speed"); a run alone in `f32` (the
///   `--precision f32 --engine scalar` check) only for the target's baseline (SSE2 on x86-64);
/// - the full-pose laws as one law (`PoseLaw`, one kernel type for them all).
///
/// 35 copies: 5 laws × (f64 + AVX2, F64x4 + AVX2, f32, F32x8 + AVX2), the 5 being the
/// attitude laws of the registry (`quadctl_core::for_each_law!`) and `PoseLaw`, one module each. What
/// does not depend on the law is not copied with it: the sampled loop's plant step is one
/// function per lane type and instruction set (`Lanes::plant_step`: 7, which every law's copy
/// calls), so a copy holds the law's tick, the continuous loop's joint step and the views.
pub trait EngineLane: Lane {
    /// The loop over `b`'s lanes (`portable`: never the AVX2 copy).
    #[doc(hidden)]
    fn run_dyn(b: &Batch<Self>, obs: &mut [&mut dyn Observer], portable: bool) -> Vec<RunOutcome>;
}

/// One law's copies of the loop for one lane type: a module holding `fly`, the baseline copy,
/// and with `[avx2]` an AVX2 copy chosen at run time.
macro_rules! law_copies {
    ($m:ident, $t:ty, $law:ty, [avx2]) => {
        #[allow(non_snake_case)]
        pub(crate) mod $m {
            use super::*;
            pub(crate) fn fly(
                b: &Batch<$t>,
                law: &$law,
                obs: &mut [&mut dyn Observer],
                portable: bool,
            ) -> Vec<RunOutcome> {
                #[cfg(target_arch = "x86_64")]
                if !portable && std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2, checked on the line above.
                    return unsafe { fly_avx2(b, law, obs) };
                }
                b.fly::<false, _, _>(law, obs)
            }

            /// The loop compiled for AVX2.
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            fn fly_avx2(
                b: &Batch<$t>,
                law: &$law,
                obs: &mut [&mut dyn Observer],
            ) -> Vec<RunOutcome> {
                b.fly::<true, _, _>(law, obs)
            }
        }
    };
    ($m:ident, $t:ty, $law:ty, []) => {
        #[allow(non_snake_case)]
        pub(crate) mod $m {
            use super::*;
            pub(crate) fn fly(
                b: &Batch<$t>,
                law: &$law,
                obs: &mut [&mut dyn Observer],
                _portable: bool,
            ) -> Vec<RunOutcome> {
                b.fly::<false, _, _>(law, obs)
            }
        }
    };
}

/// A lane type's [`EngineLane`]: its module of copies (one per attitude law of the registry,
/// and `pose`, the full-pose laws' copy), with (`[avx2]`) or without (`[]`) AVX2.
macro_rules! engine_lane {
    (
        [$m:ident: $t:ty, $isa:tt, $pose:ident]
        [$(($v:ident, $kind:literal, $class:ident, $law:ident, $params:ident, $($rest:tt)*)),*]
        $poses:tt
    ) => {
        pub(crate) mod $m {
            use super::*;
            $(law_copies!($v, $t, engine_law!($class, $law, $params, $t), $isa);)*
            law_copies!($pose, $t, PoseLaw<$t>, $isa);
        }
        impl EngineLane for $t {
            fn run_dyn(
                b: &Batch<Self>,
                obs: &mut [&mut dyn Observer],
                portable: bool,
            ) -> Vec<RunOutcome> {
                match &b.law {
                    $(AnyEngineLaw::$v(l) => $m::$v::fly(b, l, obs, portable),)*
                    AnyEngineLaw::Pose(l) => $m::$pose::fly(b, l, obs, portable),
                }
            }
        }
    };
}
quadctl_core::for_each_law!(engine_lane! lanes_f64: f64, [avx2], pose);
quadctl_core::for_each_law!(engine_lane! lanes_f32: f32, [], pose);
quadctl_core::for_each_law!(engine_lane! lanes_f64x4: F64x4, [avx2], pose);
quadctl_core::for_each_law!(engine_lane! lanes_f32x8: quadctl_core::scalar::F32x8, [avx2], pose);
