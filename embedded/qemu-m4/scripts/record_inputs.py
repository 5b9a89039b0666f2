#!/usr/bin/env python3
"""Writes data/inputs.csv, the replay's recorded input sequence, from a quadctl run.

    quadctl run xian2015-realistic --set sim.t_final_s=2.0 --out /tmp/rec
    python3 embedded/qemu-m4/scripts/record_inputs.py /tmp/rec/timeseries.csv \
        > embedded/qemu-m4/data/inputs.csv

One row per 500 Hz controller tick (every second 1 kHz row): the measured attitude qm0..qm3 and
altitude z_meas (sensor noise, latency), and the reference q_d, ω_d, ω̇_d (central differences of
ω_d; the recording has no ω̇_d column), z_d. Values are rounded to f32 and written in the
shortest decimal that reads back to the same f32, so the firmware and the host read equal bits.
"""
import csv
import struct
import sys


def f32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def short(x: float) -> str:
    x = f32(x)
    for digits in range(1, 18):
        s = f"{x:.{digits}g}"
        if f32(float(s)) == x:
            return s
    raise ValueError(x)


def main() -> None:
    rows = list(csv.DictReader(open(sys.argv[1], newline="")))
    ticks = rows[::2]
    dt = 2e-3
    out = csv.writer(sys.stdout, lineterminator="\n")
    cols = ["q0", "q1", "q2", "q3", "z", "qd0", "qd1", "qd2", "qd3", "wd1", "wd2", "wd3",
            "wdd1", "wdd2", "wdd3", "z_d"]
    out.writerow(cols)
    for k, r in enumerate(ticks):
        a, b = ticks[max(k - 1, 0)], ticks[min(k + 1, len(ticks) - 1)]
        span = dt * ((min(k + 1, len(ticks) - 1)) - max(k - 1, 0))
        wdd = [(float(b[f"wd{i}"]) - float(a[f"wd{i}"])) / span for i in (1, 2, 3)]
        vals = [float(r[c]) for c in ("qm0", "qm1", "qm2", "qm3", "z_meas", "qd0", "qd1", "qd2",
                                       "qd3", "wd1", "wd2", "wd3")]
        vals += wdd + [float(r["z_d"])]
        out.writerow([short(v) for v in vals])


if __name__ == "__main__":
    main()
