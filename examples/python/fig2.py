"""The paper's Fig. 2 (attitude tracking error e_q) from Python: one call to quadctl.run, the
columns as numpy arrays, matplotlib.

    pip install ./python matplotlib
    python examples/python/fig2.py [OUT.png]

CI runs it and checks the figure was written and the error settled.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import quadctl  # noqa: E402

out = sys.argv[1] if len(sys.argv) > 1 else "fig2_attitude_error.png"
run = quadctl.run("xian2015")
t = run["t"]

fig, (a0, av) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
a0.plot(t, run["e0"], label="$e_0$")
a0.set_ylabel("$e_0$")
for i in (1, 2, 3):
    av.plot(t, run[f"ev{i}"], label=f"$e_{{v{i}}}$")
av.set_ylabel("$e_v$")
av.set_xlabel("t (s)")
av.legend(loc="upper right")
a0.set_title("Fig. 2: attitude tracking error $e_q$ — xian2015 (quadctl from Python)")
fig.tight_layout()
fig.savefig(out, dpi=120)

m = run.metrics
print(
    f"{out}: t = 0…{t[-1]:g} s, {len(t)} rows, integrated in {run.integrate_seconds:.3f} s; "
    f"RMS of ‖e_v‖ over the metric window = {m['ev_norm_rms_window']:.3e}"
)
assert run.outcome.completed, run.outcome
