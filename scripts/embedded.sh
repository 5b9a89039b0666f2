#!/usr/bin/env bash
# The flight-computer checks (docs/embedding.md), run by CI; installs what it needs itself (the
# thumbv7em-none-eabihf target, rustup's llvm-tools, Debian's qemu-system-arm):
#
#  1. embedded/qemu-m4's replay of recorded inputs through the paper's sampled law (f32) runs on
#     an emulated Cortex-M4F (QEMU mps2-an386) and prints the same command bits as the same
#     program built for the host, and as embedded/qemu-m4/data/expected.txt (which the C API's
#     host test also matches: crates/quadctl-ffi/tests/api.rs).
#  2. For each law, a probe firmware that only constructs the law and ticks it: its image has no
#     double-precision helper (__aeabi_d*, __*df*) and no panic path (the panic handler's static
#     is gone from the image, so nothing reaches it), at opt-level 3 and "s".
#  3. The table: code size (.text of the probe minus the empty probe), state size, stack
#     high-water mark of a tick (stack painting) and instructions per tick (QEMU -icount).
#  4. The C API as a static library for the MCU.
#
# `scripts/embedded.sh --table` prints the table only (after the checks).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

rustup target add thumbv7em-none-eabihf >/dev/null
rustup component add llvm-tools >/dev/null 2>&1 || true
sysroot="$(rustc --print sysroot)"
host="$(rustc -vV | sed -n 's/^host: //p')"
bin="$sysroot/lib/rustlib/$host/bin"
[ -x "$bin/llvm-nm" ] || { echo "llvm-tools missing ($bin/llvm-nm)"; exit 1; }
if ! command -v qemu-system-arm >/dev/null; then
    echo "installing qemu-system-arm"
    DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends qemu-system-arm \
        >/dev/null 2>&1 || { apt-get update >/dev/null 2>&1 || true;
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends qemu-system-arm \
            >/dev/null; }
fi
qemu-system-arm --version | head -1

fw="$root/embedded/qemu-m4"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mcu=thumbv7em-none-eabihf

echo "== the firmware crate: fmt, clippy"
(cd "$fw" && cargo fmt --check && cargo clippy -q --release --bins -- -D warnings \
    && cargo clippy -q --release --bin probe --features law-ofb -- -D warnings)

echo "== replay on the emulated Cortex-M4F vs the host build vs data/expected.txt"
for opt in 3 s; do
    (cd "$fw" && CARGO_PROFILE_RELEASE_OPT_LEVEL=$opt cargo run -q --release --bin replay \
        --target-dir "target/o$opt") > "$work/mcu-$opt.txt"
    grep '^#' "$work/mcu-$opt.txt" | sed "s/^/opt-level $opt: /"
    grep -v '^#' "$work/mcu-$opt.txt" > "$work/mcu-$opt.cmds"
    cmp "$work/mcu-$opt.cmds" "$fw/data/expected.txt"
done
(cd "$fw" && cargo run -q --release --bin replay --target "$host" --target-dir target/host) \
    > "$work/host.cmds"
cmp "$work/host.cmds" "$fw/data/expected.txt"
# The two measuring instruments checked against known quantities: 2e6 instructions of a
# two-instruction loop are 50000 SysTick counts (40 instructions a count), and a 1000-byte array
# on the stack reads as 1000 to 1100 bytes of stack.
grep -q '^# systick counts for 2000000 instructions: 50000$' "$work/mcu-3.txt" \
    || { echo "FAIL: SysTick does not count 40 instructions a count under -icount"; exit 1; }
cal="$(sed -n 's/^# stack calibration: a 1000-byte local array: \([0-9]*\) B$/\1/p' "$work/mcu-3.txt")"
[ "$cal" -ge 1000 ] && [ "$cal" -le 1100 ] || { echo "FAIL: stack painting reads $cal B for 1000 B"; exit 1; }
echo "replay: $(wc -l < "$fw/data/expected.txt") ticks, command bits identical (MCU opt 3, MCU opt s, host)"

echo "== probes: no double-precision helper, no panic path; sizes"
# Software-double helpers of compiler-builtins (AEABI and libgcc names).
soft_double='__aeabi_d[a-z0-9]+|__aeabi_[fil2ul]+2d|__aeabi_d2[a-z]+|__(add|sub|mul|div|neg)df3|__(extend|trunc)[sd]f[sd]f2|__(fix|fixuns|float|floatun)[sd]idf|__(eq|ne|lt|le|gt|ge|un|cmp)df2|__fix(uns)?dfsi|__float(un)?sidf'
declare -A text
for opt in 3 s; do
    for law in none law-ofb law-pd law-so3 law-rise law-capi; do
        feat=(); [ "$law" = none ] || feat=(--features "$law")
        (cd "$fw" && CARGO_PROFILE_RELEASE_OPT_LEVEL=$opt cargo build -q --release --bin probe \
            "${feat[@]}" --target-dir "target/o$opt")
        elf="$fw/target/o$opt/$mcu/release/probe"
        cp "$elf" "$work/probe-$opt-$law"
        syms="$("$bin/llvm-nm" -C "$elf")"
        if grep -Eq " ($soft_double)\$" <<<"$syms"; then
            echo "FAIL: $law (opt $opt) links double-precision helpers:"
            grep -E " ($soft_double)\$" <<<"$syms"; exit 1
        fi
        if grep -Eq "PANIC_REACHED|panic_fmt|panic_bounds_check|rust_begin_unwind" <<<"$syms"; then
            echo "FAIL: $law (opt $opt) has a reachable panic path:"
            grep -E "PANIC_REACHED|panic|unwind" <<<"$syms"; exit 1
        fi
        text[$opt-$law]="$("$bin/llvm-size" -A "$elf" | awk '$1 == ".text" || $1 == ".rodata" {s += $2} END {print s}')"
    done
done
echo "probes: 4 laws and the C API's float tick x opt-level {3, s}: no double-precision helper, no panic path"

echo "== the C API as a static library for the MCU"
# The profile docs/embedding.md tells users to build it with (the probes' own).
CARGO_PROFILE_RELEASE_LTO=fat CARGO_PROFILE_RELEASE_CODEGEN_UNITS=1 CARGO_PROFILE_RELEASE_PANIC=abort \
    cargo build -q -p quadctl-ffi --release --target "$mcu" --target-dir target/ffi-mcu 2>&1 \
    | grep -v "dropping unsupported crate type" || true
mcu_lib="target/ffi-mcu/$mcu/release/libquadctl_ffi.a"
test -s "$mcu_lib"
# Its float entry points are there, defined.
lib_syms="$("$bin/llvm-nm" --defined-only "$mcu_lib" 2>/dev/null)"
grep -q " T quadctl_step_f32$" <<<"$lib_syms" || { echo "FAIL: quadctl_step_f32 not in $mcu_lib"; exit 1; }

echo "== table (Cortex-M4F, f32; code = .text + .rodata of the probe minus the empty probe)"
calib() { sed -n 's/^# systick counts for \([0-9]*\) instructions: \([0-9]*\)$/\1 \2/p' "$1"; }
printf '%-16s %-5s %9s %9s %9s %14s %12s %12s\n' law opt "code B" "state B" "stack B" "instr/tick" "µs@168MHz*" "µs@480MHz*"
for opt in 3 s; do
    read -r cal_instr cal_counts < <(calib "$work/mcu-$opt.txt")
    over="$(sed -n 's/^# loop overhead: systick counts for [0-9]* ticks \([0-9]*\)$/\1/p' "$work/mcu-$opt.txt")"
    for pair in xian2015-ofb:law-ofb pd-fullstate:law-pd geometric-so3:law-so3 rise-fullstate:law-rise; do
        name="${pair%%:*}"; law="${pair##*:}"
        line="$(grep "^# $name:" "$work/mcu-$opt.txt")"
        state="$(sed -n 's/.*(state \([0-9]*\) B).*/\1/p' <<<"$line")"
        size="$(sed -n 's/.*size_of Sampled \([0-9]*\) B.*/\1/p' <<<"$line")"
        first="$(sed -n 's/.*first tick \([0-9]*\) B.*/\1/p' <<<"$line")"
        later="$(sed -n 's/.*later \([0-9]*\) B.*/\1/p' <<<"$line")"
        stack=$(( first > later ? first : later ))
        n="$(sed -n 's/.*counts for \([0-9]*\) ticks.*/\1/p' <<<"$line")"
        counts="$(sed -n 's/.*ticks \([0-9]*\)$/\1/p' <<<"$line")"
        code=$(( ${text[$opt-$law]} - ${text[$opt-none]} ))
        awk -v name="$name" -v opt="$opt" -v code="$code" -v st="$state/$size" -v stack="$stack" \
            -v c="$counts" -v o="$over" -v n="$n" -v ci="$cal_instr" -v cc="$cal_counts" 'BEGIN {
            ipt = (c - o) * (ci / cc) / n;
            printf "%-16s %-5s %9d %9s %9d %14.0f %12.1f %12.1f\n", name, opt, code, st, stack, ipt, ipt / 168, ipt / 480 }'
    done
done
for opt in 3 s; do
    printf '%-16s %-5s %9d   (quadctl_init_xian2015_f32 + quadctl_step_f32: all four float laws behind one dispatch)\n' \
        "C API, float" "$opt" $(( ${text[$opt-law-capi]} - ${text[$opt-none]} ))
done
echo "state B: the law's own state / the whole sampled controller with its params."
echo "stack B: high-water mark of the first and of a later tick, the larger (painting; ~32 B of it is the measuring call)."
echo "instr/tick: the timed loop's count less the same loop without the tick (record decoding)."
echo "* estimates: instructions at one cycle each (no wait states, no FPU stalls); see docs/embedding.md."
echo "embedded OK"
