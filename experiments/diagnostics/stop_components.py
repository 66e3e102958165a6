"""The stop split into its parts, from evaluation files: along the approach axis, beside it, and the turn.

Reads `results.json` files (their `per_rollout` lists `axial`, `lateral`, `angle_deg`) and prints,
per file and start set, the 10/50/90th percentiles of each part and the Pearson correlation of the
sideways miss with the rotation error at the close: a policy that takes the view of a turn for
that of a sideways offset (both shift the image) would stop beside the axis by about as much as it
is turned.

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


def rows(paths: list[str]) -> list[tuple]:
    out = []
    for p in paths:
        r = json.loads(Path(p).read_text())
        for s in ("narrow", "omni"):
            pr = (r.get(s) or {}).get("per_rollout")
            if not pr or not all(k in pr for k in ("lateral", "axial", "angle_deg")):
                raise ValueError(f"{p} has no per-rollout axial/lateral/angle_deg for {s}; "
                                 "re-run its evaluation with this version of opgen")
            lat, ax, ang = (np.asarray(pr[k], float) for k in ("lateral", "axial", "angle_deg"))
            ok = np.isfinite(lat) & np.isfinite(ang) & np.isfinite(ax)
            rho = float(np.corrcoef(lat[ok], ang[ok])[0, 1]) if ok.sum() > 2 else float("nan")
            folder = Path(p).parent  # <run>/eval*/results.json: name the run (rungs share task and method)
            run = f"{folder.parent.name}: " if folder.name.startswith("eval") else ""
            out.append((f"{run}{r.get('task')} {r.get('method')} ({r.get('simulator')})", s, int(ok.sum()),
                        _pct(-ax[ok], 100.0), _pct(lat[ok], 100.0), _pct(ang[ok]), f"{rho:.2f}"))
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
        found = rows(a.results)
    except (ValueError, json.JSONDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    lines += ["| " + " | ".join(map(str, r)) + " |" for r in found]
    text = "\n".join(lines)
    print(text)
    if a.md:
        Path(a.md).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
