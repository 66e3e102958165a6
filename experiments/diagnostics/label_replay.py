"""The ceiling the labels set: rollouts of a policy that memorises its dataset perfectly.

    python experiments/diagnostics/label_replay.py preset=paper task=mug [--starts 100] \
        [--labels default "augment.close_radius=0.007" "augment.densify_radius=0.02"] \
        [--json replay.json] [--md replay.md] [--png replay_stops.png]
    python experiments/diagnostics/label_replay.py --from-json a.json b.json ... --md table.md   # tables only

At every control cycle the policy reads the pose the simulator rendered and returns the action
chunk of the dataset's nearest pose (`evaluate.rollout.label_replay_policy`): the chunk's relative
motions, executed from where the EEF is, and its gripper labels as they are. No network and no
image is involved, so where it stops is where the labelling rule and the pose density put the
close command for a policy that reproduces its labels exactly (issue 15, item 5: is 1 cm a knife
edge?). Each `--labels` entry is one labelling (a space-separated list of `augment.*` overrides,
or `default`), applied to the same trajectories.

The trajectories are the ATG stage's for the config's method and variant, planned on the task's
TRUE mesh (with the object centre estimated from the demo, as the method has it; `--centre`
puts the truth in its place, docs/stops.md "The object centre"): the diagnostic
reads the true object, so that no generator's geometry enters the measurement. The starts, the
success rule (close within 1 cm) and the collision test are the evaluation's (`eval.*`, the GT
renderer; the physics check is off: only the close command's distance is measured).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tempfile
import time
from pathlib import Path


def _augment(overrides: list[str], spec: str):
    """The augment config of one `--labels` entry (`default` or `augment.<key>=<value> ...`),
    composed with the run's overrides: hydra checks its keys and values."""
    from opgen_jax.compose import compose_config
    from opgen_jax.errors import ConfigError

    items = [] if spec.strip() == "default" else spec.split()
    if any(not i.startswith("augment.") for i in items):
        raise ConfigError(f"--labels {spec!r}: each entry is augment.<key>=<value> or 'default'")
    return compose_config([*overrides, *items]).augment


CENTRES = ("estimate", "box", "true", "true-starts", "true-refocus")


def trajectories(pipe, centre: str = "estimate", jitter_m: float = 0.0):
    """The ATG trajectories of the pipeline's config planned on the task's true mesh:
    (poses (K, 7), episode ends, stats).

    `centre` is the object centre they use: "estimate" (the method's, from the demo's masks),
    "true" (the task's bounding-box centre, which the evaluation's starts face), "true-starts"
    (the start shell about the true centre and the starts facing it, the re-focus on the
    estimate) or "true-refocus" (the other way round). "box" is the estimate with rays through the
    masks' box centres instead of their centroids (`demo_object_center(rays="box")`), for the starts
    and the re-focus. The three "true" ones read the truth: they measure what the estimate's error
    costs, and are no method's.

    `jitter_m` > 0 (with "estimate" or "box"): each start's shell centre, which it also faces, is
    the estimate moved by a uniform offset in [-jitter_m, jitter_m] along the axis the demo's rays
    fix least (`demo_center_axis`): the starts cover the estimate's uncertainty. Demo data only."""
    import dataclasses

    import numpy as np

    if centre not in CENTRES:
        raise ValueError(f"centre must be one of {CENTRES}, got {centre!r}")
    demo = pipe.demo()
    ptask = pipe.planning_task(demo, mesh=pipe.task.mesh)
    true, est = np.asarray(pipe.task.object_center, np.float64), pipe.object_center()
    if centre == "box":
        from opgen_jax.generation.centre import demo_object_center

        est = demo_object_center(demo, rays="box")
    ptask = dataclasses.replace(ptask, object_center=true if centre in ("true", "true-refocus") else est)
    start = {"true-starts": true, "true-refocus": est}.get(centre)
    if jitter_m > 0:
        if centre not in ("estimate", "box"):
            raise ValueError(f"jitter_m is for the demo's estimates ('estimate', 'box'), not centre={centre!r}")
        import jax

        from opgen_jax.generation.centre import demo_center_axis

        u = demo_center_axis(demo, rays="box" if centre == "box" else "centroid")
        t = np.asarray(jax.random.uniform(jax.random.fold_in(jax.random.key(pipe.cfg.seed), 7),
                                          (pipe.cfg.atg.num_trajectories,), minval=-jitter_m, maxval=jitter_m))
        start = est[None] + t[:, None] * u[None]
    trajs, stats = pipe.plan_trajectories(demo, ptask, start_center=start)
    return np.asarray(trajs.poses, np.float64), np.asarray(trajs.episode_ends, np.int64), stats


def replay(overrides: list[str], labels: list[str], n_starts: int | None = None, rot_weight_m: float = 0.02,
           log=print, centre: str = "estimate", jitter_m: float = 0.0) -> dict:
    """Rollouts of the label-replay policy for each labelling; returns `{"config", "labels": {spec: ...}}`.
    `centre`, `jitter_m`: the object centre the trajectories use (`trajectories`)."""
    import jax
    import numpy as np

    from opgen_jax.augment.near import near_facts
    from opgen_jax.augment.stage import label_trajectories
    from opgen_jax.compose import compose_config
    from opgen_jax.evaluate import evaluate_policy, label_replay_policy
    from opgen_jax.pipeline import Pipeline
    from opgen_jax.renderers import make_simulator
    from opgen_jax.report.stops import stop_summaries
    from opgen_jax.rundir import RunDir

    cfg = compose_config(overrides)
    ev = dataclasses.replace(cfg.eval, n_starts=n_starts or cfg.eval.n_starts, simulator="gt",
                             physics=dataclasses.replace(cfg.eval.physics, enabled=False))
    cfg = dataclasses.replace(cfg, eval=ev)
    augs = {spec: _augment(overrides, spec) for spec in labels}  # every entry checked before the long work
    out: dict = {"config": {"overrides": overrides, "n_starts": ev.n_starts, "rot_weight_m": rot_weight_m,
                            "task": cfg.task.name, "seed": cfg.seed, "centre": centre, "jitter_m": jitter_m,
                            "atg": {k: getattr(cfg.atg, k) for k in ATG_KEYS}},
                 "labels": {}}
    with tempfile.TemporaryDirectory() as tmp:
        pipe = Pipeline(cfg, RunDir(Path(tmp) / "run"), log=lambda _: None)
        demo = pipe.demo()
        t0 = time.perf_counter()
        poses, ends, stats = trajectories(pipe, centre, jitter_m)
        log(f"[replay] {len(ends)} trajectories, {len(poses)} poses on the true mesh "
            f"({time.perf_counter() - t0:.0f} s)")
        out["atg"] = {"num_trajectories": int(len(ends)), "num_points": int(len(poses)),
                      "collision_fraction": float(stats.get("collision_fraction", float("nan")))}
        sim = make_simulator("gt", pipe.task, demo, pipe.device)
        b = np.asarray(demo.bottleneck_pose, np.float64)
        for spec, acfg in augs.items():
            lab = label_trajectories(poses, ends, b, acfg)
            record: list = []
            policy = label_replay_policy(sim, lab["eef_pose"], lab["action"], rot_weight_m=rot_weight_m,
                                         record=record)
            t0 = time.perf_counter()
            res = evaluate_policy(policy, pipe.task, ev, jax.random.key(0), simulator=sim,
                                  T_eef_cam=demo.T_eef_cam, intrinsics=demo.intrinsics)
            summ = stop_summaries(res)
            cov = coverage(record, b)
            out["labels"][spec] = {"results": res, "stops": summ, "num_points": int(len(lab["eef_pose"])),
                                   "coverage": cov,
                                   "augment": {k: getattr(acfg, k) for k in AUGMENT_KEYS},
                                   **near_facts(lab["eef_pose"], lab["episode_ends"], b, lab["gripper"])}
            log(f"[replay] {spec}: " + ", ".join(
                f"{w} {res[w]['successes']}/{res[w]['n']} < 1 cm, median stop {summ[w]['median_cm'] or float('nan'):.2f} cm"
                for w in ("narrow", "omni")) + f" ({time.perf_counter() - t0:.0f} s)")
            log("[replay]   nearest dataset pose, median (p90): " + "; ".join(
                f"{band} {c['position_cm']['median']:.2f} ({c['position_cm']['p90']:.2f}) cm, "
                f"{c['angle_deg']['median']:.1f} ({c['angle_deg']['p90']:.1f})°" for band, c in cov.items()))
    return out


ATG_KEYS = ("approach_m", "approach_cone_deg", "approach_rot_deg", "anchor_orientation", "arm_base")
AUGMENT_KEYS = ("gripper_radius", "close_radius", "densify_radius", "densify_step")
COVERAGE_BANDS_M = ((0.0, 0.01), (0.01, 0.03), (0.03, 0.08), (0.08, 0.15))


def coverage(record: list, bottleneck, bands=COVERAGE_BANDS_M) -> dict:
    """How well the dataset covers the states the memoriser's rollouts visit: per distance band
    (m from the bottleneck), the number of visited poses and the median / p90 of the position
    distance (cm) and angle (deg) to the dataset pose it acted on. `record` is
    `label_replay_policy`'s (one `(poses, distance, angle)` per call); a rollout that has ended
    repeats its last pose, and those repeats are counted once."""
    import numpy as np

    b = np.asarray(bottleneck, np.float64)[4:7]
    rows, prev = [], None
    for E, d, g in record:
        E = np.asarray(E, np.float64)
        new = np.ones(len(E), bool) if prev is None or prev.shape != E.shape else np.any(E != prev, axis=-1)
        rows.append(np.stack([np.linalg.norm(E[:, 4:7] - b, axis=-1), d, g], axis=-1)[new])
        prev = E
    a = np.concatenate(rows) if rows else np.zeros((0, 3))

    def q(v, p):
        return float(np.percentile(v, p)) if len(v) else float("nan")

    out = {}
    for lo, hi in bands:
        r = a[(a[:, 0] >= lo) & (a[:, 0] < hi)]
        out[f"{100 * lo:g}-{100 * hi:g} cm"] = {
            "poses": int(len(r)),
            "position_cm": {"median": q(100 * r[:, 1], 50), "p90": q(100 * r[:, 1], 90)},
            "angle_deg": {"median": q(np.degrees(r[:, 2]), 50), "p90": q(np.degrees(r[:, 2]), 90)},
        }
    return out


def _seed(out: dict) -> int:
    """The master seed of one replay (files written before it was recorded: from the overrides)."""
    c = out["config"]
    if "seed" in c:
        return int(c["seed"])
    given = [o.split("=", 1)[1] for o in c["overrides"] if o.startswith("seed=")]
    return int(given[-1]) if given else 0


def _lead(out: dict) -> tuple[str, str]:
    """(task, the approach options in effect) of one replay, for a table's leading cells."""
    c = out["config"]
    a = c["atg"]
    atg = f"cone {a['approach_cone_deg']:g}°" + (f", turn {a['approach_rot_deg']:g}°" if a["approach_rot_deg"] else "")
    if a["approach_m"] != 0.03:  # the default approach length
        atg += f", approach {100 * a['approach_m']:g} cm"
    # the anchors' orientation before re-focus: as recorded, or as overridden (files made before it
    # was recorded); the geodesic in files made before the option existed (2026-12-21). The "arm"
    # rule's variants have no anchors.
    given = dict(o.partition("=")[::2] for o in c["overrides"])
    anchors = given.get("atg.anchor_orientation", a.get("anchor_orientation", "geodesic"))
    arm_variant = given.get("atg.variant") in ("mp_only", "mp_vrf")
    if anchors != "geodesic" and not arm_variant:
        atg += f", anchors: {anchors}"
    if (anchors == "arm" or arm_variant) and "arm_base" not in a:  # the arm's rule before 2026-12-21
        atg += " (arm: fixed base, blend)"
    if a.get("arm_base", "auto") != "auto":
        atg += f", arm base {a['arm_base']}"
    for o in c["overrides"]:  # any other ATG option the replay overrode, as given
        k, _, v = o.partition("=")
        if k == "atg.num_trajectories":  # the count asked for (the planned count may be a few less)
            atg += "" if int(v) == 200 else f", {int(v)} trajectories"
        elif k.startswith("atg.") and k[4:] not in ATG_KEYS:
            atg += f", {k[4:]}={v}"
    if c.get("centre", "estimate") != "estimate":  # a diagnostic's centre ("true*": reads the truth)
        atg += f", centre: {c['centre']}"
    if c.get("jitter_m", 0.0):
        atg += f", starts' centre ±{100 * c['jitter_m']:g} cm along the demo's axis"
    if c.get("rot_weight_m", 0.02) != 0.02:  # the replay's own setting, not the dataset's
        atg += f" (replay: {100 * c['rot_weight_m']:g} cm/rad)"
    return c["task"], atg


def _labels(r: dict) -> str:
    """The labelling in effect of one replay's entry."""
    a = r["augment"]
    close = a["gripper_radius"] if a["close_radius"] is None else a["close_radius"]
    out = f"close < {100 * close:g} cm" + (" (paper)" if a["close_radius"] is None else "")
    return out + (f", densify {100 * a['densify_radius']:g} cm" if a["densify_radius"] else "")


def markdown(outs: list[dict]) -> str:
    """The stops table (`report.stops.stop_table`) per replay, labelling and start set, with the
    label onset (the median over trajectories of the first close-labelled pose's distance)."""
    from opgen_jax.report.stops import stop_table

    rows = []
    for out in outs:
        task, atg = _lead(out)
        for r in out["labels"].values():
            onset = r["label_onset_m"]["median"]
            for w, s in r["stops"].items():
                rows.append(([task, atg, _labels(r), str(_seed(out)),
                              f"{100 * onset:.2f}" if onset is not None else "–", w], s))
    return stop_table(rows, first=("task", "ATG", "labels", "seed", "onset (cm)", "starts"))


ISSUE_TASKS = ("mug", "drill", "fryer")  # issue 15's three tasks


def _cells(outs: list[dict]) -> dict:
    """{(ATG options, labelling): {task: {seed: (Narrow %, Omni %)}}}; a later file of the same
    seed replaces an earlier one (they are the same replay)."""
    cells: dict = {}
    for out in outs:
        task, atg = _lead(out)
        for r in out["labels"].values():
            cells.setdefault((atg, _labels(r)), {}).setdefault(task, {})[_seed(out)] = (
                100 * r["stops"]["narrow"]["within"], 100 * r["stops"]["omni"]["within"])
    return cells


def _tasks(names) -> list[str]:
    """The task names in table order: issue 15's three first, then the rest alphabetically."""
    names = set(names)
    return [t for t in ISSUE_TASKS if t in names] + sorted(names - set(ISSUE_TASKS))


def _seed_mean(by_seed: dict) -> tuple[float, float]:
    vals = list(by_seed.values())
    return sum(v[0] for v in vals) / len(vals), sum(v[1] for v in vals) / len(vals)


def summary(outs: list[dict]) -> str:
    """Per (ATG options, labelling): the 1 cm success on each task ("–" where not run; the mean
    over seeds where several ran, their number in brackets), its mean over issue 15's three tasks
    where all three ran, and over every task where all ran."""
    from opgen_jax.report.tables import markdown_table

    cells = _cells(outs)
    tasks = _tasks(t for per in cells.values() for t in per)

    def cell(by_seed):
        n, o = _seed_mean(by_seed)
        return f"{n:.0f} / {o:.0f}" + (f" ({len(by_seed)})" if len(by_seed) > 1 else "")

    def mean(per, names):
        if not names or any(t not in per for t in names):
            return "–"
        m = [_seed_mean(per[t]) for t in names]
        return f"{sum(v[0] for v in m) / len(m):.1f} / {sum(v[1] for v in m) / len(m):.1f}"

    rows = [[atg, spec, *(cell(per[t]) if t in per else "–" for t in tasks),
             mean(per, list(ISSUE_TASKS) if set(ISSUE_TASKS) <= set(tasks) else []), mean(per, tasks)]
            for (atg, spec), per in cells.items()]
    return markdown_table(("ATG", "labels", *(f"{t} (N / O %)" for t in tasks), "mean: mug, drill, fryer",
                           f"mean: all {len(tasks)}"), rows, align="ll" + "r" * (len(tasks) + 2))


def seed_spread(outs: list[dict]) -> str:
    """Where a task ran under several seeds (each seed plans other trajectories from another demo):
    every seed's 1 cm success, and the range over seeds. Empty when every cell has one seed."""
    from opgen_jax.report.tables import markdown_table

    rows = []
    for (atg, spec), per in _cells(outs).items():
        for task in _tasks(per):
            by_seed = per[task]
            if len(by_seed) < 2:
                continue
            n, o = _seed_mean(by_seed)
            ns, os_ = [v[0] for v in by_seed.values()], [v[1] for v in by_seed.values()]
            rows.append([task, atg, spec, " · ".join(f"{s}: {v[0]:.0f} / {v[1]:.0f}" for s, v in sorted(by_seed.items())),
                         f"{n:.1f} / {o:.1f}", f"{min(ns):.0f}–{max(ns):.0f} / {min(os_):.0f}–{max(os_):.0f}"])
    if not rows:
        return ""
    return markdown_table(("task", "ATG", "labels", "per seed (N / O %)", "mean", "range"), rows, align="lllllr")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("overrides", nargs="*", help="config overrides, e.g. preset=paper task=mug")
    ap.add_argument("--labels", nargs="+", default=["default"],
                    help="labellings: 'default' or space-separated augment.<key>=<value> overrides")
    ap.add_argument("--starts", type=int, default=None, help="starts per set (default eval.n_starts)")
    ap.add_argument("--rot-weight", type=float, default=0.02, help="m per rad in the nearest-pose distance")
    ap.add_argument("--centre", choices=CENTRES, default="estimate",
                    help="the object centre of the trajectories: the method's estimate (default), or the truth "
                         "for all, for the starts only, or for the re-focus only (what the estimate's error costs); "
                         "box: the estimate from rays through the masks' box centres")
    ap.add_argument("--jitter-m", type=float, default=0.0,
                    help="spread each start's centre uniformly over +-this (m) along the axis the demo's rays fix "
                         "least (with --centre estimate or box)")
    ap.add_argument("--json", help="write every result here")
    ap.add_argument("--md", help="write the stops table here")
    ap.add_argument("--png", help="the share closed within x cm, per labelling (report.stops.plot_stop_cdf)")
    ap.add_argument("--max-cm", type=float, default=3.0, help="the figure's distance axis (cm)")
    ap.add_argument("--from-json", nargs="+", metavar="JSON",
                    help="no rollouts: the tables of replays written before with --json")
    args = ap.parse_args(argv)
    from opgen_jax.errors import OpgenError

    try:
        if args.from_json:
            outs = [json.loads(Path(f).read_text()) for f in args.from_json]
        else:
            outs = [replay(args.overrides, args.labels, args.starts, args.rot_weight, centre=args.centre,
                            jitter_m=args.jitter_m)]
    except (OpgenError, OSError, json.JSONDecodeError) as e:
        print(f"error: {e}")
        return 2
    table = markdown(outs) + "\n\n" + summary(outs)
    spread = seed_spread(outs)
    if spread:
        table += "\n\n" + spread
    print(table)
    if args.json and not args.from_json:
        Path(args.json).write_text(json.dumps(outs[0], indent=1))
    if args.md:
        Path(args.md).write_text(table + "\n")
    if args.png:
        from opgen_jax.report.stops import plot_stop_cdf

        seeded = len({_seed(o) for o in outs}) > 1  # then each curve says its seed
        plot_stop_cdf({f"{', '.join(_lead(o))}{f', seed {_seed(o)}' if seeded else ''}, {_labels(r)}": r["results"]
                       for o in outs for r in o["labels"].values()}, args.png, max_cm=args.max_cm)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
