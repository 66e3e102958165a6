"""Builds summary.md from this folder's replay files: the memoriser's 1-cm success and where it stops,
with the close label inside 0.7 cm (the default), inside 0.5 cm, and inside 0.5 cm with the poses
within 1 cm of the bottleneck 1 mm apart (`augment.densify_radius=0.01`). Run it in this folder."""
import json
from pathlib import Path

import numpy as np

from opgen_jax.evaluate.metrics import wilson_interval

HERE = Path(__file__).resolve().parent
TASKS = ("mug", "drill", "fryer")


ROWS = (("7", "inside 0.7 cm (the default)"), ("5", "inside 0.5 cm"),
        ("5_dense10", "inside 0.5 cm, poses 1 mm apart within 1 cm"))


def run(task, c):
    return json.loads((HERE / f"{task}_seed0_close{c}.json").read_text())["labels"]["default"]


def main():
    lines = ["| close label | " + " | ".join(f"{t} N / O (%)" for t in TASKS)
             + " | mean N [Wilson] | mean O [Wilson] | label onset, m (per task) | axial stop, median cm (N / O per task) |",
             "|---|" + "---:|" * len(TASKS) + "---:|---:|---|---|"]
    for c, name in ROWS:
        cells, k, n, onset, axial = [], {"narrow": 0, "omni": 0}, {"narrow": 0, "omni": 0}, [], []
        for t in TASKS:
            v = run(t, c)
            r = v["results"]
            cells.append(f"{r['narrow']['successes']} / {r['omni']['successes']}")
            ax = []
            for s in ("narrow", "omni"):
                k[s] += r[s]["successes"]
                n[s] += r[s]["n"]
                a = np.asarray(r[s]["per_rollout"]["axial"], float)
                ax.append(f"{-100 * np.nanmedian(a):.2f}")
            onset.append(f"{v['label_onset_m']['median']:.4f}")
            axial.append(" / ".join(ax))
        ci = {s: wilson_interval(k[s], n[s]) for s in k}
        mean = [f"{100 * k[s] / n[s]:.1f} [{100 * ci[s][0]:.0f}, {100 * ci[s][1]:.0f}]" for s in ("narrow", "omni")]
        lines.append(f"| {name} | " + " | ".join(cells) + f" | {mean[0]} | {mean[1]} | "
                     + ", ".join(onset) + " | " + "; ".join(axial) + " |")
    (HERE / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
