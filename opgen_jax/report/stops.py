"""Where rollouts stop: the distribution of to-go distances at the close command, per start set.

The paper's success criterion is a knife edge at 1 cm (the gripper closes within 1 cm of the
bottleneck). Whether a method fails by stopping a few millimetres short, or far away, is what
this summary and figure show. They read `eval/results.json` (`<set>.per_rollout.distance`).

`python -m opgen_jax.report.stops runs/*/eval/results.json --out stops.png` prints the summary
of each file and draws their histograms in one figure.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

from opgen_jax.errors import OpgenError
from opgen_jax.report.plots import _plt, save_figure

__all__ = ["stop_distances", "stop_closed", "stop_summary", "stop_summaries", "plot_stop_distances",
           "plot_stop_cdf", "plot_stop_geometry", "stop_table", "stops_note", "SUCCESS_RADIUS_M", "STOP_RADII_CM"]

SUCCESS_RADIUS_M = 0.01  # the paper's criterion: the gripper closes within 1 cm of the bottleneck
STOP_RADII_CM = (1.0, 1.5, 2.0, 3.0)  # the summary's shares: the criterion and what lies just beyond it
START_SETS = ("narrow", "omni")


def stop_distances(results: dict) -> dict[str, np.ndarray]:
    """`{start set: (n,) to-go distances (m)}` of an `eval/results.json` dict, every rollout's
    (those that never closed: where the step limit left them).

    Raises:
      OpgenError: a start set lacks `per_rollout.distance` (results written before it existed).
    """
    out = {}
    for which in START_SETS:
        if not results.get(which):
            continue
        per = results[which].get("per_rollout") or {}
        if "distance" not in per:
            raise OpgenError(f"results: '{which}.per_rollout.distance' is missing; re-run `opgen evaluate`")
        out[which] = np.asarray(per["distance"], np.float64)
    return out


def stop_closed(stats: dict) -> np.ndarray | None:
    """`(n,)` bool: which rollouts of one start set commanded the skill, or None where unknown.

    `per_rollout.closed` where the results have it; else from `per_rollout.steps` and the set's
    `closed` count: a rollout ends at a close command (before the step limit) or at the step limit
    (`evaluate.rollout`), so the ones that never closed are those with the most steps, and the
    inference is taken only when their number is `n - closed` exactly.
    """
    per = stats.get("per_rollout") or {}
    if per.get("closed") is not None:
        return np.asarray(per["closed"], bool)
    steps, k = per.get("steps"), stats.get("closed")
    if steps is None or not isinstance(k, int) or isinstance(k, bool):
        return None
    steps = np.asarray(steps)
    if k == len(steps):
        return np.ones(len(steps), bool)
    if len(steps) == 0:
        return None
    ran_out = steps == steps.max()
    return ~ran_out if int(ran_out.sum()) == len(steps) - k else None


def stop_summary(distances: np.ndarray, radius: float = SUCCESS_RADIUS_M, closed: np.ndarray | None = None,
                 *, nearest: np.ndarray | None = None, angle_deg: np.ndarray | None = None) -> dict:
    """Summary of where the rollouts of one start set stopped.

    Args:
      distances: `(n,)` to-go distances, m.
      radius: the success radius, m.
      closed: `(n,)` bool, the rollouts that commanded the skill; None: unknown (then every
        distance counts as a stop, and `never_closed` is None).
      nearest: `(n,)` the closest each rollout came to the bottleneck, m (`per_rollout.nearest`);
        adds `came_within` (the share that came within `radius` at some step, closed or not).
      angle_deg: `(n,)` rotation error at the stop, degrees (`per_rollout.angle_deg`); adds
        `angle_median_deg` (of the rollouts that closed).

    Returns:
      `{n, n_closed, never_closed (share), mean_cm, median_cm, q10_cm, q25_cm, q75_cm, q90_cm,
      within, within_1cm, within_1.5cm, within_2cm, within_3cm}`: the quantiles are of the
      distances at the close command (None if no rollout closed); the shares are of all n
      rollouts that closed within each distance (a rollout that never closed is within none), so
      `within` (the share within `radius`) is the success rate; `came_within` and
      `angle_median_deg` as above (None without `nearest` / `angle_deg`). `{"n": 0}` for no rollouts.
    """
    d = np.asarray(distances, np.float64)
    if d.size == 0:
        return {"n": 0}
    c = np.ones(d.size, bool) if closed is None else np.asarray(closed, bool)
    if c.shape != d.shape:
        raise OpgenError(f"stop_summary: {c.size} closed flags for {d.size} distances")
    at = d[c]
    out = {"n": int(d.size), "n_closed": int(c.sum()), "never_closed": None if closed is None else float(np.mean(~c))}
    if at.size:
        q = np.quantile(at, [0.1, 0.25, 0.5, 0.75, 0.9]) * 100
        out.update(mean_cm=float(at.mean() * 100), median_cm=float(q[2]), q10_cm=float(q[0]), q25_cm=float(q[1]),
                   q75_cm=float(q[3]), q90_cm=float(q[4]))
    else:
        out.update(dict.fromkeys(("mean_cm", "median_cm", "q10_cm", "q25_cm", "q75_cm", "q90_cm")))
    out["within"] = float(np.mean(c & (d < radius)))
    out["came_within"] = None if nearest is None else float(np.mean(np.asarray(nearest, np.float64) < radius))
    a = None if angle_deg is None else np.asarray(angle_deg, np.float64)[c]
    out["angle_median_deg"] = None if a is None or a.size == 0 else float(np.median(a))
    for r in STOP_RADII_CM:
        out[f"within_{r:g}cm"] = float(np.mean(c & (d < r / 100)))
    return out


def stop_summaries(results: dict, radius: float = SUCCESS_RADIUS_M) -> dict[str, dict]:
    """`{start set: stop_summary}` of an `eval/results.json` dict (`stop_distances` raises for old ones)."""
    return {w: stop_summary(d, radius, stop_closed(results[w]), **_stop_geometry(results[w], d.size))
            for w, d in stop_distances(results).items()}


def _per_rollout(stats: dict, keys: tuple[str, ...], n: int) -> dict[str, np.ndarray]:
    """The lists `keys` of one start set's `per_rollout` as float arrays, each where present and of
    length n (results written before 2026-12-15's session 10 lack the stop geometry)."""
    per = stats.get("per_rollout") or {}
    return {k: np.asarray(per[k], np.float64) for k in keys if per.get(k) is not None and len(per[k]) == n}


def _stop_geometry(stats: dict, n: int) -> dict:
    """`stop_summary`'s `nearest` and `angle_deg` arguments, where the results have them."""
    return _per_rollout(stats, ("nearest", "angle_deg"), n)


def stops_note(results: dict | None) -> str | None:
    """Why `results` give no stop distances (None: they do): a line for a report."""
    if results is None:
        return "no eval/results.json (the evaluation has not run)"
    try:
        if not stop_distances(results):
            return "eval/results.json has no start set"
    except OpgenError:
        return ("eval/results.json has no per-rollout distances (written before `per_rollout` existed); "
                "re-run `opgen evaluate` for them")
    return None


def _pct(x) -> str:
    return "–" if x is None else f"{100 * x:.0f}%"


def _cm(x) -> str:
    return "–" if x is None else f"{x:.2f}"


STOP_HEADER = ("n", "closed", "median (cm)", "p10 (cm)", "p90 (cm)",
               *(f"< {r:g} cm" for r in STOP_RADII_CM), "never closed", "came < 1 cm", "angle at close (°)")


def stop_row(s: dict) -> list[str]:
    """The cells of `STOP_HEADER` for one `stop_summary`."""
    if not s.get("n"):
        return ["0"] + ["–"] * (len(STOP_HEADER) - 1)
    return [str(s["n"]), str(s["n_closed"]), _cm(s["median_cm"]), _cm(s["q10_cm"]), _cm(s["q90_cm"]),
            *(_pct(s[f"within_{r:g}cm"]) for r in STOP_RADII_CM), _pct(s["never_closed"]),
            _pct(s.get("came_within")), "–" if s.get("angle_median_deg") is None else f"{s['angle_median_deg']:.0f}"]


def stop_table(rows: list[tuple[list[str], dict]], first: tuple[str, ...] = ("starts",)) -> str:
    """A Markdown table: per row its leading cells (`first`) and a `stop_summary`."""
    from opgen_jax.report.tables import markdown_table

    return markdown_table((*first, *STOP_HEADER), [[*lead, *stop_row(s)] for lead, s in rows],
                          align="l" * len(first) + "r" * len(STOP_HEADER))


def _at_close(res: dict, which: str) -> tuple[np.ndarray, dict] | None:
    """(distances at the close command, summary) of one start set, or None if it has none."""
    d = stop_distances(res).get(which)
    if d is None or d.size == 0:
        return None
    c = stop_closed(res[which])
    return (d if c is None else d[c]), stop_summary(d, SUCCESS_RADIUS_M, c)


def _never(s: dict) -> str:
    return "closing unknown" if s["never_closed"] is None else f"{100 * s['never_closed']:.0f}% never closed"


def plot_stop_distances(runs: dict[str, dict], path: str | os.PathLike, *, max_cm: float = 10.0,
                        bin_mm: float = 2.5, radius: float = SUCCESS_RADIUS_M) -> Path:
    """Histograms of the to-go distances at the close command, one panel per start set.

    Rollouts that never closed are left out of the histogram (their share is in the legend), so a
    curve's mass is the share of rollouts that closed; where closing is unknown (old results) all
    rollouts are drawn.

    Args:
      runs: `{label: results dict}` (`eval/results.json` contents); each needs `per_rollout`.
      path: PNG to write.
      max_cm: the last bin collects everything beyond it.
      bin_mm: bin width.
      radius: the success radius, drawn as a line.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, len(START_SETS), figsize=(5.5 * len(START_SETS), 3.6), sharey=True)
    edges = np.arange(0.0, max_cm + 1e-9, bin_mm / 10.0)
    for ax, which in zip(np.atleast_1d(axes), START_SETS, strict=True):
        for label, res in runs.items():
            got = _at_close(res, which)
            if got is None:
                continue
            d, s = got
            ax.hist(np.minimum(d * 100, max_cm - 1e-6), bins=edges, histtype="step", linewidth=1.6,
                    weights=np.full(d.size, 1.0 / s["n"]),
                    label=f"{label}: {100 * s['within']:.0f}% < {radius * 100:g} cm, median "
                          f"{_cm(s['median_cm'])} cm, {_never(s)}")
        ax.axvline(radius * 100, color="k", linestyle="--", linewidth=1)
        ax.set_title(which.capitalize())
        ax.set_xlabel(f"to-go distance at the close (cm); last bin >= {max_cm - bin_mm / 10:g}")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="upper center")
    np.atleast_1d(axes)[0].set_ylabel("share of rollouts")
    return save_figure(fig, path)


def plot_stop_cdf(runs: dict[str, dict], path: str | os.PathLike, *, max_cm: float = 10.0,
                  radius: float = SUCCESS_RADIUS_M) -> Path:
    """Per start set, the share of rollouts that closed within x cm, one line per run: many runs
    compare on one figure. A line's height at the 1 cm line is the run's success rate; where it
    levels off below 1, the rest never closed (or closed farther than `max_cm`)."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(START_SETS), figsize=(5.5 * len(START_SETS), 3.8), sharey=True)
    x = np.linspace(0.0, max_cm, 401)
    for ax, which in zip(np.atleast_1d(axes), START_SETS, strict=True):
        for label, res in runs.items():
            got = _at_close(res, which)
            if got is None:
                continue
            d, s = got
            y = np.searchsorted(np.sort(d * 100), x, side="left") / s["n"]  # share closed at < x cm
            ax.plot(x, y, linewidth=1.4, label=f"{label} ({100 * s['within']:.0f}%)")
        ax.axvline(radius * 100, color="k", linestyle="--", linewidth=1)
        ax.set_title(which.capitalize())
        ax.set_xlabel("to-go distance at the close (cm)")
        ax.set_xlim(0, max_cm)
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6, loc="upper left")
    np.atleast_1d(axes)[0].set_ylabel("share of rollouts closed within x")
    return save_figure(fig, path)


def _geometry(stats: dict) -> dict | None:
    """One start set's per-rollout stop geometry as arrays, or None where the results lack it."""
    per = stats.get("per_rollout") or {}
    need = ("distance", "lateral", "axial", "angle_deg")
    n = len(per.get("distance") or [])
    out = _per_rollout(stats, need, n)
    if len(out) < len(need):
        return None
    out["success"] = np.asarray(per.get("success") or [False] * n, bool)
    c = stop_closed(stats)
    out["closed"] = np.ones(n, bool) if c is None else c
    at = per.get("angle_at") or {}
    out["angle_at"] = {k: np.array([np.nan if v is None else v for v in vals], np.float64)
                       for k, vals in at.items() if len(vals) == n}
    return out


def plot_stop_geometry(results: dict, path: str | os.PathLike, *, radius: float = SUCCESS_RADIUS_M,
                       max_cm: float = 10.0) -> Path | None:
    """Where one run's rollouts stopped, in the bottleneck's frame, and how they were turned.

    Top, per start set: each rollout's stop, its distance before the bottleneck along the approach
    axis (-axial) against its offset across it (lateral), in cm; green succeeded, red closed
    elsewhere, grey never closed; the dashed arc is the success radius. Bottom: the rotation error
    to the bottleneck orientation when each rollout first came within 8, 5 and 3 cm, and at the
    close. Needs `per_rollout.lateral`, `axial` and `angle_deg` (evaluations since 2026-12-15's
    session 10); returns None, drawing nothing, for results without them.
    """
    sets = {w: g for w in START_SETS if results.get(w) and (g := _geometry(results[w])) is not None}
    if not sets:
        return None
    plt = _plt()
    fig, axes = plt.subplots(2, len(sets), figsize=(5.2 * len(sets), 7.2), squeeze=False)
    t = np.linspace(0.0, np.pi / 2, 50)
    for j, (which, g) in enumerate(sets.items()):
        ax = axes[0, j]
        x = np.clip(-g["axial"] * 100, -2.0, max_cm)  # the frame's edges hold the rollouts beyond them
        y = np.clip(g["lateral"] * 100, 0.0, max_cm)
        for mask, colour, name in ((~g["closed"], "0.6", "never closed"), (g["closed"] & ~g["success"], "tab:red", "closed"),
                                   (g["success"], "tab:green", f"< {radius * 100:g} cm")):
            if mask.any():
                ax.scatter(x[mask], y[mask], s=12, c=colour, label=f"{name} ({int(mask.sum())})", alpha=0.8)
        ax.plot(radius * 100 * np.cos(t), radius * 100 * np.sin(t), "k--", linewidth=1)
        ax.plot(-radius * 100 * np.cos(t), radius * 100 * np.sin(t), "k--", linewidth=1)
        ax.set_xlabel("before the bottleneck along its approach axis (cm)")
        ax.set_ylabel("across the axis (cm)")
        ax.set_title(f"{which.capitalize()}: where the rollouts stopped")
        ax.set_xlim(-2.2, max_cm + 0.2)
        ax.set_ylim(0, max_cm + 0.2)
        ax.set_aspect("equal", adjustable="box")
        ax.legend(fontsize=7, loc="upper right")
        ax = axes[1, j]
        cols = [(f"first within {k}", v[np.isfinite(v)]) for k, v in g["angle_at"].items()]
        cols.append(("at the close", g["angle_deg"][g["closed"]]))
        ax.boxplot([v if v.size else [np.nan] for _, v in cols], showfliers=True)
        ax.set_xticks(range(1, len(cols) + 1), [f"{name}\n(n={v.size})" for name, v in cols], fontsize=7)
        ax.set_ylabel("rotation error to the bottleneck (°)")
        ax.set_ylim(0, 180)
        ax.grid(alpha=0.3, axis="y")
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Stop-distance summary and histogram of eval/results.json files.")
    p.add_argument("results", nargs="+", help="eval/results.json files")
    p.add_argument("--out", default="stops.png", help="PNG to write")
    args = p.parse_args(argv)
    runs = {}
    for f in args.results:
        res = json.loads(Path(f).read_text())
        label = f"{res.get('task', '?')}/{res.get('method', '?')}" + (f"/{res['generator']}" if res.get("generator") else "")
        if label in runs:
            label = f"{label} ({Path(f).parent.parent.name})"
        runs[label] = res
        for which, summ in stop_summaries(res).items():
            print(label, which, json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in summ.items()}))
    print(plot_stop_distances(runs, args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
