"""Builds summary.md (this folder's tables) from the replay files of this folder and of the two
folders it is compared with; run it in this folder: `python summary.py`.

Three rules for the arm's part (rows): "geodesic" (no arm: the anchors on the start-goal geodesic,
`../2026-12-20_cpu_label_replay*/`), "arm, before" (the arm's rule to 2026-12-21: a fixed base,
orientation free, blend into the goal; `../2026-12-21_cpu_label_replay_anchor_arm/`) and "arm"
(the joint-space line, this folder)."""
import json
from pathlib import Path

import numpy as np

from opgen_jax.evaluate.metrics import wilson_interval

HERE = Path(__file__).resolve().parent
R = HERE.parent
BEFORE = R / "2026-12-21_cpu_label_replay_anchor_arm"
TASKS = ("mug", "drill", "fryer")


def wilson(k, n):
    """The 95 % Wilson interval in percent."""
    lo, hi = wilson_interval(k, n)
    return 100 * lo, 100 * hi


def res(path, label="default"):
    if not path.exists():
        return None
    return json.loads(path.read_text())["labels"][label]


def op_file(rule, task, seed):
    """`op`'s replay. The geodesic's: seed 0 from the 2026-12-20 folder (the 0.7 cm close label),
    the first three tasks' seeds 1-2 from its seeds folder, bin, coffee_pot and plane's seeds 1-2
    from this one (`*_op_geodesic.json`, session 23)."""
    if rule == "geodesic":
        if seed == 0:
            d = json.loads((R / "2026-12-20_cpu_label_replay" / f"{task}_cone30.json").read_text())["labels"]
            return next(v for v in d.values() if v["augment"]["close_radius"] == 0.007)
        if task in TASKS:
            return res(R / "2026-12-20_cpu_label_replay_seeds" / f"{task}_seed{seed}.json")
        return res(HERE / f"{task}_seed{seed}_op_geodesic.json")
    return res((BEFORE if rule == "arm, before" else HERE) / f"{task}_seed{seed}_op.json")


def variant_file(rule, task, variant):
    """A variant's seed-0 replay; the geodesic's for bin, coffee_pot and plane are this folder's
    `*_geodesic.json` (session 23)."""
    if rule == "geodesic":
        if task not in TASKS:
            return res(HERE / f"{task}_seed0_{variant}_geodesic.json")
        return res(R / "2026-12-20_cpu_label_replay_variants" / f"{task}_{variant}.json")
    if rule == "arm, before" and variant in ("mp_only", "mp_vrf"):
        return res(R / "2026-12-20_cpu_label_replay_variants" / f"{task}_{variant}.json")  # the arm's rule then
    return res((BEFORE if rule == "arm, before" else HERE) / f"{task}_seed0_{variant}.json")


def mp(d, digits=1):
    """'median (p90)' of a distribution record."""
    return f"{d['median']:.{digits}f} ({d['p90']:.{digits}f})"


def cell(r):
    n, o = r["results"]["narrow"], r["results"]["omni"]
    return n["successes"], o["successes"], o.get("collisions")


def row(name, rule, seeds, rs, tasks, pooled=False):
    """A table row: per task the mean over `seeds` of Narrow / Omni successes (Omni collisions),
    then the rates over all of `rs` (`{(task, seed): replay}`) with Wilson intervals, and with
    `pooled` Narrow and Omni together."""
    per_task = []
    for t in tasks:
        c = [cell(rs[(t, s)]) for s in seeds]
        per_task.append(f"{sum(x[0] for x in c) / len(c):.0f} / {sum(x[1] for x in c) / len(c):.0f} "
                        f"({sum(x[2] or 0 for x in c) / len(c):.0f})")
    kn, ko = sum(cell(r)[0] for r in rs.values()), sum(cell(r)[1] for r in rs.values())
    n = 100 * len(rs)
    (ln, hn), (lo, ho) = wilson(kn, n), wilson(ko, n)
    seed = "–".join(map(str, (seeds[0], seeds[-1]))) if len(seeds) > 1 else str(seeds[0])
    out = (f"| {name} | {rule} | {seed} | " + " | ".join(per_task)
           + f" | {100 * kn / n:.1f} [{ln:.0f}, {hn:.0f}] / {100 * ko / n:.1f} [{lo:.0f}, {ho:.0f}]")
    if pooled:
        both = wilson(kn + ko, 2 * n)
        out += f" | {50 * (kn + ko) / n:.1f} [{both[0]:.0f}, {both[1]:.0f}]"
    return out + " |"


lines = ["# Summary (built by summary.py from the replay files)", "",
         "## 1 cm success of the memoriser, Narrow / Omni (of 100 each), Omni collisions in brackets", ""]
lines += ["| variant | rule | seed | " + " | ".join(TASKS) + " | mean N / O [Wilson 95 % of the pooled rate] |",
          "| :--- | :--- | :--- | " + " | ".join("---:" for _ in TASKS) + " | :--- |"]
for seeds in ((0,), (0, 1, 2)):
    for rule in ("geodesic", "arm, before", "arm"):
        rs = {(t, s): op_file(rule, t, s) for t in TASKS for s in seeds}
        if all(v is not None for v in rs.values()):
            lines.append(row("`op`", rule, seeds, rs, TASKS))
for variant in ("no_vrf", "linear", "mp_only", "mp_vrf"):
    for rule in ("geodesic", "arm, before", "arm"):
        if variant in ("mp_only", "mp_vrf") and rule == "geodesic":
            continue  # no anchors: only the arm's rule
        rs = {(t, 0): variant_file(rule, t, variant) for t in TASKS}
        if all(v is not None for v in rs.values()):
            lines.append(row(f"`{variant}`", rule, (0,), rs, TASKS))

lines += ["", "## Where the trajectories turn (roll_agreement.py, seed 0, `op`), median (p90)", "",
          "| task | rule | to the goal's orientation, 3–8 cm (°) | 8–15 cm (°) | step rotation, 3–8 cm (°) | "
          "nearest other trajectory's orientation, 3–8 cm (°) |", "| :--- | :--- | ---: | ---: | ---: | ---: |"]
rolls = [(t, rule, f) for t in ("drill", "mug") for rule, f in (
    ("geodesic", BEFORE / f"roll_{t}_seed0_geodesic.json"), ("arm, before", BEFORE / f"roll_{t}_seed0_arm.json"),
    ("arm", HERE / f"roll_{t}_seed0_arm.json"))]
rolls += [("bin", rule, HERE / f"roll_bin_seed0_{rule}.json") for rule in ("geodesic", "arm")]  # session 23
for t, rule, f in rolls:
    b = json.loads(f.read_text())["bands"]
    lines.append(f"| {t} | {rule} | {mp(b['3-8 cm']['to_goal_deg'])} | {mp(b['8-15 cm']['to_goal_deg'])} | "
                 f"{mp(b['3-8 cm']['step_rotation_deg'])} | {mp(b['3-8 cm']['orientation_deg'])} |")

lines += ["", "## How near a label the memoriser's rollouts stay (label_replay.py `coverage`, seed 0, `op`), median (p90)", "",
          "| task | rule | nearest label, 3–8 cm: position (cm), angle (°) | 8–15 cm | 1–3 cm |", "| :--- | :--- | :--- | :--- | :--- |"]
for t in ("drill", "mug"):
    for rule, f in (("geodesic", BEFORE / f"coverage_{t}_seed0_geodesic.json"), ("arm, before", BEFORE / f"coverage_{t}_seed0_arm.json"),
                    ("arm", HERE / f"{t}_seed0_op.json")):
        c = json.loads(f.read_text())["labels"]["default"]["coverage"]
        near = [f"{mp(c[band]['position_cm'], 2)}, {mp(c[band]['angle_deg'])}" for band in ("3-8 cm", "8-15 cm", "1-3 cm")]
        lines.append(f"| {t} | {rule} | " + " | ".join(near) + " |")

# Six tasks (bin, coffee_pot and plane replayed with the new arm on 2026-12-21, session 23)
SIX = ("mug", "drill", "fryer", "bin", "coffee_pot", "plane")
lines += ["", "## Six tasks: 1 cm success, Narrow / Omni (of 100 each), Omni collisions in brackets", "",
          "The paper's Table II (simulation, six tasks, a trained policy, not a memoriser): OP 83.33, "
          "w/o VRF 80.83, MP only 75, MP + VRF 6.67, Linear 95 (% success).", "",
          "| variant | rule | seed | " + " | ".join(SIX) + " | mean N / O [Wilson 95 %] | N and O pooled |",
          "| :--- | :--- | :--- | " + " | ".join("---:" for _ in SIX) + " | :--- | :--- |"]
for rule, seeds in (("geodesic", (0,)), ("geodesic", (0, 1, 2)), ("arm, before", (0,)), ("arm", (0,)), ("arm", (0, 1, 2))):
    rs = {(t, s): op_file(rule, t, s) for t in SIX for s in seeds}
    if all(v is not None for v in rs.values()):
        lines.append(row("`op`", rule, seeds, rs, SIX, pooled=True))
for rule, variants in (("arm", ("no_vrf", "mp_only", "mp_vrf", "linear")), ("geodesic", ("no_vrf", "linear"))):
    for variant in variants:
        rs = {(t, 0): variant_file(rule, t, variant) for t in SIX}
        if all(v is not None for v in rs.values()):
            lines.append(row(f"`{variant}`", rule, (0,), rs, SIX, pooled=True))

# Where the memoriser's stop lies across the approach axis (session 24): `lateral` is the stop's
# offset from the bottleneck across its approach axis (evaluate/rollout.py), `stop` the whole offset
lines += ["", "## Six tasks: where `op`'s memoriser stops, seeds 0–2, Narrow / Omni (each median the mean of the three seeds' medians)", "",
          "| task | rule | 1 cm success (of 300) | stop (cm) | across the approach axis (cm) | angle (°) |",
          "| :--- | :--- | ---: | ---: | ---: | ---: |"]
lat, sr = [], []
for t in SIX:
    for rule in ("geodesic", "arm"):
        rs = [op_file(rule, t, s) for s in (0, 1, 2)]
        if any(r is None or "lateral_median" not in r["results"]["narrow"] for r in rs):
            continue
        res_ = [r["results"] for r in rs]

        def med(key, scale, res_=res_):
            return " / ".join(f"{scale * sum(x[w][key] for x in res_) / len(res_):.2f}" for w in ("narrow", "omni"))

        k = " / ".join(str(sum(x[w]["successes"] for x in res_)) for w in ("narrow", "omni"))
        lines.append(f"| {t} | {rule} | {k} | {med('dist_median', 100)} | {med('lateral_median', 100)} | "
                     f"{med('angle_median_deg', 1)} |")
        for x in res_:
            for w in ("narrow", "omni"):
                lat.append(x[w]["lateral_median"])
                sr.append(x[w]["sr"])
if len(lat) > 2:
    r = float(np.corrcoef(lat, sr)[0, 1])
    lines += ["", f"The stop's median offset across the approach axis against the 1 cm success rate, over the "
              f"{len(lat)} (task, rule, seed, start set) rows above: Pearson r = {r:.2f} (the rows share "
              "tasks and datasets, so they are not independent samples)."]

# The same with the trajectories planned about the true object centre (a diagnostic: no method may
# read it; `label_replay.py --centre true`, `*_op_true.json`, session 24), against the estimate
# from the demo's masks (the method's own, `*_op.json`), the arm's anchors both
lines += ["", "## The object centre: the estimate from the demo's masks against the true centre (`op`, arm's anchors)", "",
          "| task | seed | centre | 1 cm success N / O | across the approach axis N / O (cm) | stop N / O (cm) |",
          "| :--- | :--- | :--- | :--- | :--- | :--- |"]
for f in sorted(HERE.glob("*_op_true.json")):
    t, seed = f.name.split("_seed")[0], int(f.name.split("_seed")[1].split("_")[0])
    for centre, r in (("estimate", res(HERE / f"{t}_seed{seed}_op.json")), ("true", res(f))):
        x = r["results"]
        lines.append(f"| {t} | {seed} | {centre} | {x['narrow']['successes']} / {x['omni']['successes']} | "
                     + " / ".join(f"{100 * x[w]['lateral_median']:.2f}" for w in ("narrow", "omni")) + " | "
                     + " / ".join(f"{100 * x[w]['dist_median']:.2f}" for w in ("narrow", "omni")) + " |")

(HERE / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
