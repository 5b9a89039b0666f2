#!/usr/bin/env python3
"""Runs every documented example: each fenced ``sh`` and ``python`` block of README.md and
docs/*.md, the ``>>>`` examples of the Python package's docstrings (doctest) and the literal
(``::``) code blocks of those docstrings.

A shell block runs line by line (``\\`` continues a line) with bash, in a fresh temporary
directory per block (so that a block's later lines see its earlier outputs); ``quadctl`` and
``cargo run --release -p quadctl --`` run the binary the tests built ($QUADCTL). A line ending
in ``# exit N`` must exit N, every other 0. A block preceded by the HTML comment
``<!-- example: not run (why) -->`` is listed as not run, with the reason: a synopsis with
placeholders, a command CI runs in a step of its own. A Python block runs with this
interpreter (the test venv's, quadctl installed). The doctests run first, in this process; the
blocks then run two at a time (each in its own directory), their lines printed in order.

Usage: QUADCTL=target/release/quadctl python scripts/doc_examples.py [FILE.md ...]
Exit 0 when every example ran as documented, 1 otherwise (each failure printed with its file
and line).
"""

from __future__ import annotations

import concurrent.futures
import doctest
import importlib
import inspect
import os
import re
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SKIP = re.compile(r"<!--\s*example:\s*not run\s*\((.+?)\)\s*-->")
EXIT = re.compile(r"#\s*exit\s+(\d+)\b")
TIMEOUT_S = 600


def blocks(path: Path):
    """(line, info, text, skip reason or None) of each fenced block of `path`."""
    lines = path.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        # A fence: three backticks, then the language and any attributes (```sh title="…").
        m = re.match(r"^\s*```\s*([\w-]*)", lines[i])
        if not m:
            i += 1
            continue
        start, info = i, m.group(1)
        j = i + 1
        while j < len(lines) and not re.match(r"^\s*```\s*$", lines[j]):
            j += 1
        prev = next((lines[k] for k in range(start - 1, -1, -1) if lines[k].strip()), "")
        s = SKIP.search(prev)
        yield start + 1, info, "\n".join(lines[start + 1 : j]), s.group(1) if s else None
        i = j + 1


def commands(text: str):
    """The commands of a shell block: continued lines joined, comments and blanks dropped."""
    out, cur = [], ""
    for raw in text.splitlines():
        line = raw.rstrip()
        if not cur and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if line.endswith("\\"):
            cur += line[:-1] + " "
            continue
        out.append(cur + line)
        cur = ""
    if cur:
        out.append(cur)
    return out


def run_sh(text: str, qbin: str, where: str, log: list[str]) -> list[str]:
    errors = []
    # Any `quadctl` of a line (after `&&`, in a pipe) is the binary under test.
    env = {**os.environ, "PATH": f"{Path(qbin).resolve().parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    with tempfile.TemporaryDirectory(prefix="quadctl-doc-") as d:
        for cmd in commands(text):
            m = EXIT.search(cmd)
            want = int(m.group(1)) if m else 0
            line = re.sub(r"^\s*cargo run --release -p quadctl --", f"{qbin}", cmd)
            line = re.sub(r"^\s*quadctl\b", qbin, line)
            t = time.time()
            try:
                p = subprocess.run(
                    ["bash", "-c", line],
                    cwd=d,
                    env=env,
                    capture_output=True,
                    text=True,
                    timeout=TIMEOUT_S,
                )
            except subprocess.TimeoutExpired:
                log.append(f"  FAILED (over {TIMEOUT_S} s)  {cmd[:100]}")
                errors.append(f"{where}: `{cmd}` ran over {TIMEOUT_S} s")
                continue
            took = time.time() - t
            status = "ok" if p.returncode == want else "FAILED"
            log.append(f"  {status} {took:5.1f} s  {cmd[:100]}")
            if p.returncode != want:
                errors.append(
                    f"{where}: `{cmd}` exited {p.returncode}, the docs say {want}:\n"
                    + textwrap.indent((p.stderr or p.stdout)[-2000:], "    ")
                )
    return errors


def run_py(code: str, where: str, log: list[str]) -> list[str]:
    with tempfile.TemporaryDirectory(prefix="quadctl-doc-") as d:
        t = time.time()
        try:
            p = subprocess.run(
                [sys.executable, "-c", code], cwd=d, capture_output=True, text=True, timeout=TIMEOUT_S
            )
        except subprocess.TimeoutExpired:
            return [f"{where}: the Python block ran over {TIMEOUT_S} s"]
        took = time.time() - t
    ok = p.returncode == 0
    log.append(f"  {'ok' if ok else 'FAILED'} {took:5.1f} s  python block")
    if ok:
        return []
    return [f"{where}: the Python block failed:\n" + textwrap.indent(p.stderr[-3000:], "    ")]


def literal_blocks(doc: str):
    """The code of each reST literal block (a paragraph ending in ``::``, then an indented
    block) of a docstring that imports something: the runnable examples."""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if not line.rstrip().endswith("::"):
            continue
        j = i + 1
        while j < len(lines) and not lines[j].strip():
            j += 1
        body = []
        while j < len(lines) and (not lines[j].strip() or lines[j].startswith("    ")):
            body.append(lines[j])
            j += 1
        code = textwrap.dedent("\n".join(body)).strip()
        if re.search(r"^(import|from) ", code, re.M):
            yield code


def docstrings(mod):
    yield mod.__name__, inspect.getdoc(mod) or ""
    for name, obj in vars(mod).items():
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and getattr(
            obj, "__module__", ""
        ) == mod.__name__:
            yield f"{mod.__name__}.{name}", inspect.getdoc(obj) or ""


def python_docs(tasks: list) -> list[str]:
    """Runs the doctests here (in this process: they import the package); adds the docstrings'
    literal code blocks to `tasks`."""
    errors = []
    for name in ["quadctl", "quadctl.quaternion", "quadctl.errors", "quadctl.rotorpy"]:
        mod = importlib.import_module(name)
        t = time.time()
        with tempfile.TemporaryDirectory(prefix="quadctl-doc-") as d:
            here = os.getcwd()
            os.chdir(d)
            try:
                r = doctest.testmod(mod, verbose=False, report=True)
            finally:
                os.chdir(here)
        print(f"  {'ok' if r.failed == 0 else 'FAILED'} {time.time() - t:5.1f} s  doctest {name}: {r.attempted} examples")
        if r.failed:
            errors.append(f"{name}: {r.failed} of {r.attempted} doctest examples failed (above)")
        for where, doc in docstrings(mod):
            for code in literal_blocks(doc):
                tasks.append((f"docstring of {where}", "python", code))
    return errors


def main() -> int:
    qbin = os.environ.get("QUADCTL") or str(ROOT / "target/release/quadctl")
    if not os.access(qbin, os.X_OK):
        print(f"error: no quadctl binary at `{qbin}` (set QUADCTL)", file=sys.stderr)
        return 1
    files = [Path(a) for a in sys.argv[1:]] or [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    errors, tasks, skipped = [], [], []
    for f in files:
        rel = f.resolve().relative_to(ROOT) if f.resolve().is_relative_to(ROOT) else f
        for line, info, text, skip in blocks(f):
            info = {"bash": "sh", "shell": "sh", "console": "sh", "py": "python"}.get(info, info)
            if info not in ("sh", "python"):
                continue
            where = f"{rel}:{line}"
            if skip:
                skipped.append(f"{where}: {skip}")
                continue
            tasks.append((where, info, text))
    print("Python docstrings: doctests")
    errors += python_docs(tasks)

    # The examples are independent (a temporary directory each): two at a time, on the two
    # cores CI has; each one's lines are printed together, in the documents' order.
    def one(task):
        where, info, text = task
        log: list[str] = [f"{where} ({info})"]
        errs = run_sh(text, qbin, where, log) if info == "sh" else run_py(text, where, log)
        return log, errs

    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        for log, errs in pool.map(one, tasks):
            print("\n".join(log), flush=True)
            errors += errs
    ran = len(tasks)
    for s in skipped:
        print(f"not run: {s}")
    for e in errors:
        print(f"error: {e}", file=sys.stderr)
    print(f"{ran} blocks run, {len(skipped)} not run, {len(errors)} failed")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
