//! The law's evaluation behind a function boundary: a sampled tick (the input, then RK4 of the
//! law's state over the tick) and one stage of the continuous loop, each one function per law,
//! lane type and instruction set, called by the loop once per tick or stage. The law's kernel is
//! inlined into these, not into every place of the loop that evaluates it (a tick's four stages
//! and the continuous step's four), which keeps the engine's build in bounds. The price is in
//! the continuous loop, a call per stage: `run xian2015` executes about 13 % more instructions
//! in its loop than with its stages inlined (callgrind); a sampled campaign, a call per tick,
//! about 3 % (README "Speed").

use super::*;
use quadctl_core::batch::LaneTick;

/// Where the law is evaluated: the lanes' measurement, plant and reference, and the step
/// (`Some(k)`: at step `k`, where a law may reuse another batch's shared terms,
/// [`EngineLaw::prepare_at`]).
#[derive(Clone, Copy)]
pub(super) struct At<'a, S: Lane> {
    pub(super) k: Option<u64>,
    pub(super) meas: &'a OutputMeasurement<S>,
    pub(super) plant: &'a PlantState<S>,
    pub(super) reference: &'a FullReference<Elem<S>>,
    pub(super) flat: &'a FlatSample<Elem<S>>,
}

/// The law's state buffers of a tick: the state and the RK4's derivative, argument and result.
pub(super) struct TickBufs<'a, X> {
    pub(super) x: &'a X,
    pub(super) d: &'a mut X,
    pub(super) xs: &'a mut X,
    pub(super) next: &'a mut X,
}

type Kernel<S, L> = <L as EngineLaw<S>>::K;

/// One evaluation of the continuous loop: every lane's command, diagnostics and held terms,
/// and (`failed`: only when a live lane failed a check, else stale) each live lane's first
/// failed check.
pub(super) struct StageOut<S: Lane, L: EngineLaw<S>> {
    pub(super) command: Command<S>,
    pub(super) diag: <Kernel<S, L> as LaneLaw<S>>::Diag,
    pub(super) hold: <Kernel<S, L> as LaneLaw<S>>::Hold,
    pub(super) failed: bool,
    pub(super) error: [Option<quadctl_core::ControlError>; MAX_LANES],
}

/// A sampled tick's command, diagnostics, held terms and errors.
pub(super) type Tick<S, L> =
    LaneTick<S, <Kernel<S, L> as LaneLaw<S>>::Diag, <Kernel<S, L> as LaneLaw<S>>::Hold>;

#[inline(always)]
fn prepare<S: Lane, L: EngineLaw<S>>(
    law: &L,
    at: &At<'_, S>,
) -> (<Kernel<S, L> as LaneLaw<S>>::Prepared, Mask<S>) {
    match at.k {
        Some(k) => law.prepare_at(k, at.meas, at.plant, at.reference, at.flat),
        None => law.prepare(at.meas, at.plant, at.reference, at.flat),
    }
}

/// Defines `$name::<AVX2>` (always inlined into the loop) calling one of two functions that are
/// never inlined, built for the target's baseline and for AVX2, around the body `$body`.
macro_rules! outlined {
    (
        $(#[$doc:meta])*
        fn $name:ident / $base:ident / $avx2:ident ($($arg:ident: $ty:ty),*) -> $ret:ty
        $body:block
    ) => {
        $(#[$doc])*
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub(super) fn $name<const AVX2: bool, S: Lane, L: EngineLaw<S>>($($arg: $ty),*) -> $ret {
            #[cfg(target_arch = "x86_64")]
            if AVX2 {
                // SAFETY: `AVX2` is set only by the loop's AVX2 copy, which `copies` calls
                // only after `is_x86_feature_detected!("avx2")`.
                return unsafe { $avx2::<S, L>($($arg),*) };
            }
            $base::<S, L>($($arg),*)
        }

        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        fn $base<S: Lane, L: EngineLaw<S>>($($arg: $ty),*) -> $ret $body

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[inline(never)]
        #[allow(clippy::too_many_arguments)]
        unsafe fn $avx2<S: Lane, L: EngineLaw<S>>($($arg: $ty),*) -> $ret $body
    };
}

outlined! {
    /// A sampled tick of period `h` at `at`: the law's input, then RK4 of its state from
    /// `bufs.x` into `bufs.next` with the first stage's `sgn` terms held
    /// ([`quadctl_core::batch::tick_lanes_to`]; `dead` lanes keep no error), its outcome
    /// written to `out` (in place: several hundred bytes of lanes).
    fn tick / tick_baseline / tick_avx2 (
        law: &L,
        at: &At<'_, S>,
        bufs: TickBufs<'_, <Kernel<S, L> as LaneLaw<S>>::State>,
        h: S,
        dead: &[bool],
        out: &mut Option<Tick<S, L>>
    ) -> () {
        let (pre, ok) = prepare(law, at);
        let (x, d, xs, next) = (bufs.x, bufs.d, bufs.xs, bufs.next);
        *out = Some(tick_lanes_to(law.kernel(), x, d, xs, next, &pre, ok, h, dead));
    }
}

outlined! {
    /// One evaluation of the continuous loop at `at` and law state `x`, with the held terms
    /// `hold` (`None`: the step's start, which computes them), the state derivative written
    /// to `d`; its command, diagnostics, held terms and each live lane's first failed check
    /// (its input guards, then the stage's checks) written to `out` (field by field: the
    /// errors only when a check failed).
    fn stage / stage_baseline / stage_avx2 (
        law: &L,
        at: &At<'_, S>,
        x: &<Kernel<S, L> as LaneLaw<S>>::State,
        hold: Option<&<Kernel<S, L> as LaneLaw<S>>::Hold>,
        d: &mut <Kernel<S, L> as LaneLaw<S>>::State,
        dead: &[bool; MAX_LANES],
        out: &mut Option<StageOut<S, L>>
    ) -> () {
        let k = law.kernel();
        let (pre, ok) = prepare(law, at);
        let hold = match hold {
            Some(h) => *h,
            None => k.hold(x, &pre),
        };
        let st = k.stage(x, &pre, &hold, d);
        let st_ok = st.ok();
        let failed = !all(ok & st_ok);
        let o = match out {
            Some(o) => {
                (o.command, o.diag, o.hold, o.failed) = (st.command, st.diag, hold, failed);
                o
            }
            None => out.insert(StageOut {
                command: st.command,
                diag: st.diag,
                hold,
                failed,
                error: [None; MAX_LANES],
            }),
        };
        if failed {
            for l in 0..MAX_LANES {
                o.error[l] = None;
                if l >= S::LANES || dead[l] {
                    continue;
                }
                if !mask_lane(ok, l) {
                    o.error[l] = k.prepare_error(&pre, l);
                }
                if o.error[l].is_none() && !mask_lane(st_ok, l) {
                    o.error[l] = k.stage_error(&st, l);
                }
            }
        }
    }
}
