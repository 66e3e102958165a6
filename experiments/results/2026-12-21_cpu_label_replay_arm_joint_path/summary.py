"""Builds summary.md (this folder's tables) from the replay files of this folder and of the two
folders it is compared with; run it in this folder: `python summary.py`.

Three rules for the arm's part (rows): "geodesic" (no arm: the anchors on the start-goal geodesic,
`../2026-12-20_cpu_label_replay*/`), "arm, before" (the arm's rule to 2026-12-21: a fixed base,
orientation free, blend into the goal; `../2026-12-21_cpu_label_replay_anchor_arm/`) and "arm"
(the joint-space line, this folder)."""
import json
from pathlib import Path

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
    if rule == "geodesic":
        if seed == 0:
            return res(R / "2026-12-20_cpu_label_replay" / f"{task}_cone30.json", "augment.close_radius=0.007")
        return res(R / "2026-12-20_cpu_label_replay_seeds" / f"{task}_seed{seed}.json")
    return res((BEFORE if rule == "arm, before" else HERE) / f"{task}_seed{seed}_op.json")


def variant_file(rule, task, variant):
    if rule == "geodesic":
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


lines = ["# Summary (built by summary.py from the replay files)", "",
         "## 1 cm success of the memoriser, Narrow / Omni (of 100 each), Omni collisions in brackets", ""]
lines += ["| variant | rule | seed | " + " | ".join(TASKS) + " | mean N / O [Wilson 95 % of the pooled rate] |",
          "| :--- | :--- | :--- | " + " | ".join("---:" for _ in TASKS) + " | :--- |"]
rows = []
for seeds in ((0,), (0, 1, 2)):
    for rule in ("geodesic", "arm, before", "arm"):
        rs = {(t, s): op_file(rule, t, s) for t in TASKS for s in seeds}
        if any(v is None for v in rs.values()):
            continue
        per_task = []
        for t in TASKS:
            c = [cell(rs[(t, s)]) for s in seeds]
            per_task.append(f"{sum(x[0] for x in c) / len(c):.0f} / {sum(x[1] for x in c) / len(c):.0f} "
                            f"({sum(x[2] or 0 for x in c) / len(c):.0f})")
        kn = sum(cell(r)[0] for r in rs.values())
        ko = sum(cell(r)[1] for r in rs.values())
        n = 100 * len(rs)
        ln, hn = wilson(kn, n)
        lo, ho = wilson(ko, n)
        rows.append(f"| `op` | {rule} | {'–'.join(map(str, (seeds[0], seeds[-1]))) if len(seeds) > 1 else seeds[0]} | "
                    + " | ".join(per_task) + f" | {100 * kn / n:.1f} [{ln:.0f}, {hn:.0f}] / {100 * ko / n:.1f} [{lo:.0f}, {ho:.0f}] |")
for variant in ("no_vrf", "linear", "mp_only", "mp_vrf"):
    for rule in ("geodesic", "arm, before", "arm"):
        if variant in ("mp_only", "mp_vrf") and rule == "geodesic":
            continue  # no anchors: only the arm's rule
        rs = {t: variant_file(rule, t, variant) for t in TASKS}
        if any(v is None for v in rs.values()):
            continue
        per_task = [f"{cell(rs[t])[0]} / {cell(rs[t])[1]} ({cell(rs[t])[2] or 0})" for t in TASKS]
        kn, ko = sum(cell(r)[0] for r in rs.values()), sum(cell(r)[1] for r in rs.values())
        ln, hn = wilson(kn, 300)
        lo, ho = wilson(ko, 300)
        rows.append(f"| `{variant}` | {rule} | 0 | " + " | ".join(per_task)
                    + f" | {kn / 3:.1f} [{ln:.0f}, {hn:.0f}] / {ko / 3:.1f} [{lo:.0f}, {ho:.0f}] |")
lines += rows

lines += ["", "## Where the trajectories turn (roll_agreement.py, seed 0, `op`), median (p90)", "",
          "| task | rule | to the goal's orientation, 3–8 cm (°) | 8–15 cm (°) | step rotation, 3–8 cm (°) | "
          "nearest other trajectory's orientation, 3–8 cm (°) |", "| :--- | :--- | ---: | ---: | ---: | ---: |"]
for t in ("drill", "mug"):
    for rule, f in (("geodesic", BEFORE / f"roll_{t}_seed0_geodesic.json"), ("arm, before", BEFORE / f"roll_{t}_seed0_arm.json"),
                    ("arm", HERE / f"roll_{t}_seed0_arm.json")):
        b = json.loads(f.read_text())["bands"]
        lines.append(f"| {t} | {rule} | {mp(b['3-8 cm']['to_goal_deg'])} | {mp(b['8-15 cm']['to_goal_deg'])} | "
                     f"{mp(b['3-8 cm']['step_rotation_deg'])} | {mp(b['3-8 cm']['orientation_deg'])} |")
for rule in ("geodesic", "arm"):  # bin (session 23): both rules replayed in this folder
    b = json.loads((HERE / f"roll_bin_seed0_{rule}.json").read_text())["bands"]
    lines.append(f"| bin | {rule} | {mp(b['3-8 cm']['to_goal_deg'])} | {mp(b['8-15 cm']['to_goal_deg'])} | "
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


def geodesic_seed0(task):
    """The geodesic's seed-0 replay under the close label of every other row (0.7 cm)."""
    d = json.loads((R / "2026-12-20_cpu_label_replay" / f"{task}_cone30.json").read_text())["labels"]
    return next(v for v in d.values() if v["augment"]["close_radius"] == 0.007)


def six_row(name, rule, seeds, rs):
    per_task = []
    for t in SIX:
        c = [cell(rs[(t, s)]) for s in seeds]
        per_task.append(f"{sum(x[0] for x in c) / len(c):.0f} / {sum(x[1] for x in c) / len(c):.0f} "
                        f"({sum(x[2] or 0 for x in c) / len(c):.0f})")
    kn, ko = sum(cell(r)[0] for r in rs.values()), sum(cell(r)[1] for r in rs.values())
    n = 100 * len(rs)
    (ln, hn), (lo, ho) = wilson(kn, n), wilson(ko, n)
    both = wilson(kn + ko, 2 * n)
    seed = "–".join(map(str, (seeds[0], seeds[-1]))) if len(seeds) > 1 else str(seeds[0])
    return (f"| {name} | {rule} | {seed} | " + " | ".join(per_task)
            + f" | {100 * kn / n:.1f} [{ln:.0f}, {hn:.0f}] / {100 * ko / n:.1f} [{lo:.0f}, {ho:.0f}]"
            + f" | {50 * (kn + ko) / n:.1f} [{both[0]:.0f}, {both[1]:.0f}] |")


lines += ["", "## Six tasks: 1 cm success, Narrow / Omni (of 100 each), Omni collisions in brackets", "",
          "The paper's Table II (simulation, six tasks, a trained policy, not a memoriser): OP 83.33, "
          "w/o VRF 80.83, MP only 75, MP + VRF 6.67, Linear 95 (% success).", "",
          "| variant | rule | seed | " + " | ".join(SIX) + " | mean N / O [Wilson 95 %] | N and O pooled |",
          "| :--- | :--- | :--- | " + " | ".join("---:" for _ in SIX) + " | :--- | :--- |"]
six = {(t, 0): geodesic_seed0(t) for t in SIX}
lines.append(six_row("`op`", "geodesic", (0,), six))


def geodesic(task, seed):
    """The geodesic's replays: seed 0 and the first three tasks' seeds 1-2 from the 2026-12-20
    folders; bin, coffee_pot and plane's seeds 1-2 from this folder (`*_op_geodesic.json`)."""
    if seed == 0:
        return geodesic_seed0(task)
    if task in TASKS:
        return res(R / "2026-12-20_cpu_label_replay_seeds" / f"{task}_seed{seed}.json")
    return res(HERE / f"{task}_seed{seed}_op_geodesic.json")


geo3 = {(t, s): geodesic(t, s) for t in SIX for s in (0, 1, 2)}
if all(v is not None for v in geo3.values()):
    lines.append(six_row("`op`", "geodesic", (0, 1, 2), geo3))
before = {(t, 0): res(BEFORE / f"{t}_seed0_op.json") for t in SIX}
if all(v is not None for v in before.values()):
    lines.append(six_row("`op`", "arm, before", (0,), before))
for seeds in ((0,), (0, 1, 2)):
    rs = {(t, s): res(HERE / f"{t}_seed{s}_op.json") for t in SIX for s in seeds}
    if all(v is not None for v in rs.values()):
        lines.append(six_row("`op`", "arm", seeds, rs))
for variant in ("no_vrf", "mp_only", "mp_vrf", "linear"):
    rs = {(t, 0): res(HERE / f"{t}_seed0_{variant}.json") for t in SIX}
    if all(v is not None for v in rs.values()):
        lines.append(six_row(f"`{variant}`", "arm", (0,), rs))
for variant in ("no_vrf", "linear"):  # the anchors on the geodesic: 2026-12-20 for three tasks, here for the others
    rs = {(t, 0): res(R / "2026-12-20_cpu_label_replay_variants" / f"{t}_{variant}.json") if t in TASKS
          else res(HERE / f"{t}_seed0_{variant}_geodesic.json") for t in SIX}
    if all(v is not None for v in rs.values()):
        lines.append(six_row(f"`{variant}`", "geodesic", (0,), rs))

(HERE / "summary.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
