#!/usr/bin/env bash
# The README's test command: the Rust tests, the C header's check (tools/header-check), then the
# Python package built from this checkout (`pip install ./python`, maturin) and its tests — API,
# bit-identity with the CLI, the laws per tick, RotorPy flights — and the Python example, in a
# venv this script makes itself (target/py-venv, or $QUADCTL_VENV). Needs cargo, python3 (with
# venv) and a C compiler (cc: the C API's example is compiled and run by crates/quadctl-ffi's
# tests); nothing else. Then every documented example (scripts/doc_examples.py).
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

echo "== Rust tests"
cargo test --workspace --release

echo "-- $SECONDS s"; echo "== the C header is what cbindgen generates (tools/header-check: its own workspace)"
cargo run -q --manifest-path tools/header-check/Cargo.toml --target-dir target/header-check

echo "-- $SECONDS s"; echo "== Python: venv, test requirements, the package from ./python"
venv="${QUADCTL_VENV:-$PWD/target/py-venv}"
[ -x "$venv/bin/python" ] || python3 -m venv "$venv"
pip=("$venv/bin/pip" install -q --disable-pip-version-check)
"${pip[@]}" -r python/requirements-test.txt
"${pip[@]}" --force-reinstall --no-deps ./python

echo "-- $SECONDS s"; echo "== Python tests (QUADCTL: the CLI built by the Rust tests above)"
QUADCTL="$PWD/target/release/quadctl" "$venv/bin/python" -m pytest -q -rs python/tests

echo "-- $SECONDS s"; echo "== Python example: the paper's Fig. 2"
out="$(mktemp -d)"
"$venv/bin/python" examples/python/fig2.py "$out/fig2.png"
test -s "$out/fig2.png"

echo "-- $SECONDS s"; echo "== documented examples: README.md's and docs/*.md's sh and python blocks, the Python docstrings"
QUADCTL="$PWD/target/release/quadctl" "$venv/bin/python" scripts/doc_examples.py
echo "tests OK in $SECONDS s"
