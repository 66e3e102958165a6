"""The stop split into its parts, from evaluation files: along the approach axis, beside it, and the turn.

Reads `results.json` files (their `per_rollout` lists `axial`, `lateral`, `angle_deg`) and prints,
per file and start set, the 10/50/90th percentiles of each part and the Pearson correlation of the
sideways miss with the rotation error at the close: a policy that takes the view of a turn for
that of a sideways offset (both shift the image) would stop beside the axis by about as much as it
is turned. Evaluations since 2026-12-22 also record both signed (`offset_xy`, `turn_deg`), and
then a second table tests that reading by direction: a tilt about the bottleneck frame's x
shifts the view along y and one about y along x, so a policy that takes the one for the other
stops off along y in proportion to its tilt about x (and along x with its tilt about y), while
the same-axis pairs are the control.

    python experiments/diagnostics/stop_components.py runs/*/eval*/results.json [--md out.md]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np


def _pct(v: np.ndarray, scale: float = 1.0) -> str:
    return " / ".join(f"{x * scale:.2f}" for x in np.percentile(v, [10, 50, 90]))


def _name(p: str, r: dict) -> str:
    """The row's name; a file in `<run>/eval*/` also names its run (rungs share task and method)."""
    folder = Path(p).parent
    run = f"{folder.parent.name}: " if folder.name.startswith("eval") else ""
    return f"{run}{r.get('task')} {r.get('method')} ({r.get('simulator')})"


def _closed(per_rollout: dict, n: int) -> np.ndarray:
    """Which rollouts closed: a never-closed one's last pose is recorded too, but it is no stop (the
    report's "Where rollouts stop" counts the closed ones alone)."""
    return np.asarray(per_rollout.get("closed", [True] * n), bool)


def rows(results: dict[str, dict]) -> list[tuple]:
    """Per file (path -> its results) and start set: the percentiles of the stop's parts."""
    out = []
    for p, r in results.items():
        for s in ("narrow", "omni"):
            if not r.get(s):
                continue  # a start set this evaluation did not run
            pr = r[s].get("per_rollout")
            if not pr or not all(k in pr for k in ("lateral", "axial", "angle_deg")):
                raise ValueError(f"{p} has no per-rollout axial/lateral/angle_deg for {s}; "
                                 "re-run its evaluation with this version of opgen")
            lat, ax, ang = (np.asarray(pr[k], float) for k in ("lateral", "axial", "angle_deg"))
            ok = np.isfinite(lat) & np.isfinite(ang) & np.isfinite(ax) & _closed(pr, len(lat))
            rho = float(np.corrcoef(lat[ok], ang[ok])[0, 1]) if ok.sum() > 2 else float("nan")
            out.append((_name(p, r), s, int(ok.sum()),
                        _pct(-ax[ok], 100.0), _pct(lat[ok], 100.0), _pct(ang[ok]), f"{rho:.2f}"))
    return out


def _fit(off_cm: np.ndarray, turn: np.ndarray) -> str:
    """`slope (cm/°), r` of a least-squares line through (turn, offset)."""
    if len(off_cm) < 3 or np.std(turn) == 0 or np.std(off_cm) == 0:
        return "–"
    slope = float(np.polyfit(turn, off_cm, 1)[0])
    return f"{slope:+.3f}, {float(np.corrcoef(turn, off_cm)[0, 1]):+.2f}"


def direction_rows(results: dict[str, dict]) -> list[tuple]:
    """Per file and start set with signed stops: the fits of offset y on turn x and x on turn y (the
    pairs a turn-for-offset confusion couples), and the same-axis pairs."""
    out = []
    for p, r in results.items():
        for s in ("narrow", "omni"):
            pr = (r.get(s) or {}).get("per_rollout") or {}
            if "offset_xy" not in pr or "turn_deg" not in pr:
                continue
            off = np.asarray(pr["offset_xy"], float).reshape(-1, 2) * 100.0
            turn = np.asarray(pr["turn_deg"], float).reshape(-1, 3)
            ok = np.isfinite(off).all(1) & np.isfinite(turn).all(1) & _closed(pr, len(off))
            off, turn = off[ok], turn[ok]
            out.append((_name(p, r), s, int(ok.sum()),
                        _fit(off[:, 1], turn[:, 0]), _fit(off[:, 0], turn[:, 1]),
                        _fit(off[:, 0], turn[:, 0]), _fit(off[:, 1], turn[:, 1])))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("results", nargs="+")
    p.add_argument("--md", default=None)
    a = p.parse_args(argv)
    for f in a.results:
        if not Path(f).is_file():
            print(f"error: {f} does not exist", file=sys.stderr)
            return 2
    head = ("run", "starts", "closed", "before the bottleneck along its axis, p10 / 50 / 90 (cm)",
            "beside the axis, p10 / 50 / 90 (cm)", "rotation error at the close, p10 / 50 / 90 (°)",
            "Pearson r (beside, rotation)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    try:
        results = {f: json.loads(Path(f).read_text()) for f in a.results}
        found = rows(results)
    except (ValueError, json.JSONDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in found]
    signed = direction_rows(results)
    if signed:
        head = ("run", "starts", "closed", "offset y on turn x: slope (cm/°), r", "offset x on turn y: slope, r",
                "control: x on turn x", "control: y on turn y")
        lines += ["", "By direction (signed, in the bottleneck frame; the first two pairs are the ones a view "
                  "shift couples):", "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        lines += ["| " + " | ".join(map(str, r)) + " |" for r in signed]
    text = "\n".join(lines)
    print(text)
    if a.md:
        Path(a.md).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
