#!/usr/bin/env python3
"""The campaign fault matrix: each fault stops a campaign, `--resume` ends it, and the outputs
must be the bytes of the same campaign run without a fault.

    QUADCTL=target/release/quadctl python3 scripts/campaign_faults.py [--runs N]

Faults: SIGKILL at 0.3 s, mid-run, once every run is logged (during the final write), and again
during the resume; SIGINT, SIGTERM and SIGHUP, once and twice; a run log cut in the middle of a
row; the disk full while logging and on the final write (a tmpfs of a few hundred kB: as root, or
in a user namespace through `unshare -rm`; skipped, and said, where neither is possible).

Compared with the uninterrupted campaign: runs.csv and runs.parquet byte for byte, summary.json
but for its timing (`wall_seconds`, `drone_steps_per_second`). Exit 0 when every fault resumes
to those bytes, 1 otherwise, naming the fault.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time

Q = os.environ.get("QUADCTL") or shutil.which("quadctl") or "target/release/quadctl"
CAMPAIGN = "robustness-paper"
TIMING = {"wall_seconds", "drone_steps_per_second"}


def default_signals():
    # A background job of a shell (CI runs this script so) inherits SIGINT ignored, and quadctl
    # keeps an ignored signal ignored: the campaigns here get the default disposition back.
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start(out, runs, *extra):
    return subprocess.Popen(
        [Q, "-q", "campaign", CAMPAIGN, "--runs", str(runs), "-j", "1", "--out", out, *extra],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_signals,
    )


def resume(out, check=True):
    r = subprocess.run([Q, "-q", "campaign", "--resume", out], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"--resume {out} exited {r.returncode}: {r.stderr.strip()}")
    return r


def logged(out):
    """Rows of the run log (its header excluded), 0 before it exists."""
    try:
        with open(os.path.join(out, "runlog.csv"), "rb") as f:
            return max(0, f.read().count(b"\n") - 1)
    except FileNotFoundError:
        return 0


def wait_rows(p, out, n, timeout=120):
    t = time.monotonic()
    while logged(out) < n:
        if p.poll() is not None:
            raise RuntimeError(f"the campaign ended (exit {p.returncode}) before {n} rows")
        if time.monotonic() - t > timeout:
            raise RuntimeError(f"fewer than {n} rows after {timeout} s")
        time.sleep(0.001)


def summary(out):
    with open(os.path.join(out, "summary.json")) as f:
        return {k: v for k, v in json.load(f).items() if k not in TIMING}


def differences(ref, out):
    bad = []
    for name in ["runs.csv", "runs.parquet"]:
        with open(os.path.join(ref, name), "rb") as a, open(os.path.join(out, name), "rb") as b:
            if a.read() != b.read():
                bad.append(name)
    if summary(ref) != summary(out):
        a, b = summary(ref), summary(out)
        bad.append("summary.json (" + ", ".join(k for k in a if a.get(k) != b.get(k)) + ")")
    return bad


def stop(p, sig, times, expect):
    for i in range(times):
        p.send_signal(sig)
        if i + 1 < times:
            # The second signal once the first one's stopping note is out.
            time.sleep(0.05)
    code = p.wait(timeout=60)
    if code != expect:
        raise RuntimeError(f"exit {code}, expected {expect}: {p.stderr.read().strip()}")


def faults(runs):
    half = runs // 2

    def kill_early(out):
        p = start(out, runs)
        time.sleep(0.3)
        p.kill()
        p.wait()

    def kill_mid(out):
        p = start(out, runs)
        wait_rows(p, out, half)
        p.kill()
        p.wait()

    def kill_final_write(out):
        p = start(out, runs)
        wait_rows(p, out, runs)
        p.kill()
        p.wait()

    def kill_during_resume(out):
        kill_mid(out)
        p = subprocess.Popen(
            [Q, "-q", "campaign", "--resume", out],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            preexec_fn=default_signals,
        )
        wait_rows(p, out, half + runs // 4)
        p.kill()
        p.wait()

    def signalled(sig, times, code):
        def f(out):
            p = start(out, runs)
            wait_rows(p, out, runs // 3)
            stop(p, sig, times, code)

        return f

    def half_written_row(out):
        kill_mid(out)
        path = os.path.join(out, "runlog.csv")
        with open(path, "rb") as f:
            data = f.read()
        last = data.rstrip(b"\n").rfind(b"\n")
        # Cut the last row in its middle, as a kill inside a write leaves it.
        with open(path, "wb") as f:
            f.write(data[: last + 1 + (len(data) - last) // 2])

    return [
        ("SIGKILL at 0.3 s", kill_early),
        ("SIGKILL mid-run", kill_mid),
        ("SIGKILL once every run is logged (the final write)", kill_final_write),
        ("SIGKILL during the resume", kill_during_resume),
        ("SIGINT", signalled(signal.SIGINT, 1, 130)),
        ("SIGINT twice", signalled(signal.SIGINT, 2, 130)),
        ("SIGTERM", signalled(signal.SIGTERM, 1, 143)),
        ("SIGTERM twice", signalled(signal.SIGTERM, 2, 143)),
        ("SIGHUP", signalled(signal.SIGHUP, 1, 129)),
        ("a run log cut in the middle of a row", half_written_row),
    ]


def disk_full(ref, runs, work):
    """The disk full while logging and on the final write, on a tmpfs; [] where none mounts."""
    log_bytes = os.path.getsize(os.path.join(ref, "runlog.csv"))
    results = []
    for name, size in [
        ("the disk full while logging", log_bytes // 2),
        # Room for the run log and the small files beside it, not for the final outputs
        # (runs.csv, runs.parquet, the figures and campaign.html: about 10 times the log).
        ("the disk full on the final write", log_bytes + 160 * 1024),
    ]:
        mnt = os.path.join(work, "full")
        os.makedirs(mnt, exist_ok=True)
        m = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", mnt], capture_output=True
        )
        if m.returncode != 0:
            return None
        try:
            out = os.path.join(mnt, "c")
            p = start(out, runs)
            code = p.wait(timeout=300)
            err = p.stderr.read()
            if code == 0:
                results.append((name, [f"exit 0 on a {size}-byte disk"], ""))
                continue
            if "No space left" not in err:
                results.append((name, [f"exit {code} without naming the disk: {err.strip()}"], ""))
                continue
            said = f"exit {code} with {logged(out)} rows logged on a {size // 1024} kB disk"
            if "final" in name and logged(out) != runs:
                results.append((name, ["the disk filled before the final write"], said))
                continue
            # Room again (the files stay where they are): the resume ends it.
            subprocess.run(["mount", "-o", "remount,size=256m", mnt], check=True)
            resume(out)
            results.append((name, differences(ref, out), said))
        finally:
            subprocess.run(["umount", mnt], capture_output=True)
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=400)
    ap.add_argument("--disk-full-only", metavar="REF", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.disk_full_only:
        work = tempfile.mkdtemp(prefix="quadctl-faults-ns-")
        r = disk_full(a.disk_full_only, a.runs, work)
        print(json.dumps(r))
        return 0
    work = tempfile.mkdtemp(prefix="quadctl-faults-")
    failed = []
    try:
        ref = os.path.join(work, "ref")
        subprocess.run(
            [Q, "-q", "campaign", CAMPAIGN, "--runs", str(a.runs), "-j", "1", "--out", ref],
            check=True,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for name, fault in faults(a.runs):
            out = os.path.join(work, f"f{len(failed)}-{abs(hash(name))}")
            t = time.monotonic()
            try:
                fault(out)
                done = logged(out)
                for _ in range(3):
                    if resume(out, check=False).returncode == 0:
                        break
                bad = differences(ref, out)
            except Exception as e:  # a fault that could not be staged or resumed
                bad = [str(e)]
                done = "?"
            print(f"{'ok  ' if not bad else 'FAIL'} {name}: {done} of {a.runs} rows before the"
                  f" resume, {time.monotonic() - t:.1f} s{'' if not bad else ': ' + '; '.join(bad)}")
            if bad:
                failed.append(name)
        if os.geteuid() == 0:
            full = disk_full(ref, a.runs, work)
        else:
            r = subprocess.run(
                ["unshare", "-rm", sys.executable, __file__, "--runs", str(a.runs),
                 "--disk-full-only", ref],
                capture_output=True, text=True,
            )
            full = json.loads(r.stdout) if r.returncode == 0 and r.stdout.strip() else None
        if full is None:
            print("skipped: the disk-full faults (no tmpfs could be mounted here)")
        for name, bad, said in full or []:
            print(f"{'ok  ' if not bad else 'FAIL'} {name}: {said}{'' if not bad else ': ' + '; '.join(bad)}")
            if bad:
                failed.append(name)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if failed:
        print(f"{len(failed)} fault(s) did not resume to the uninterrupted bytes: {failed}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
