"""Plain-text and Markdown tables: stage timings, success rates, the paper's Tables I and II."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["markdown_table", "timings_table", "results_table", "format_sr"]

STAGE_ORDER = ("demo", "generate", "atg", "dataset", "policy", "eval", "report")
STAGE_NAMES = {
    "demo": "data collection (scripted demo)",
    "generate": "3D generation (views + field + mesh)",
    "atg": "anchored trajectory generation",
    "dataset": "rendering + labelling",
    "policy": "policy training",
    "eval": "closed-loop evaluation",
    "report": "report",
}


def markdown_table(header: Sequence[str], rows: Sequence[Sequence], align: str | None = None) -> str:
    """A GitHub-flavoured Markdown table; `align` is one of l/r/c per column."""
    align = align or "l" + "r" * (len(header) - 1)
    sep = {"l": ":---", "r": "---:", "c": ":---:"}
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "| " + " | ".join(sep[a] for a in align) + " |"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def timings_table(timings: dict, total: float | None = None) -> str:
    """Stage timings like the paper's "Computing Statistics" (§IV-A)."""
    rows = []
    for k in STAGE_ORDER:
        if k in timings:
            rows.append((STAGE_NAMES[k], f"{timings[k]:.1f} s"))
    for k, v in timings.items():
        if k not in STAGE_ORDER:
            rows.append((k, f"{v:.1f} s"))
    if total is not None:
        rows.append(("**total (this invocation)**", f"{total:.1f} s"))
    return markdown_table(("stage", "time"), rows)


def format_sr(s: dict) -> str:
    """`sr% [lo, hi]` with the Wilson interval."""
    lo, hi = s["wci"]
    return f"{100 * s['sr']:.0f}% [{100 * lo:.0f}, {100 * hi:.0f}]"


def results_table(results: Sequence[dict]) -> str:
    """One row per run: success (Wilson 95% interval), to-go distance, collisions, physics."""
    rows = []
    for r in results:
        for which in ("narrow", "omni"):
            s = r.get(which)
            if not s:
                continue
            phys = s.get("physical_successes")
            rows.append((r.get("task"), r.get("method"), r.get("variant"), which, f"{s['successes']}/{s['n']}",
                         format_sr(s), f"{100 * s['dist_mean']:.1f} cm", s.get("collisions", ""),
                         "" if phys is None else f"{phys}/{s['n']}"))
    return markdown_table(("task", "method", "variant", "starts", "successes", "success [95% CI]",
                           "to-go", "collisions", "physical"), rows, align="lllllrrrr")
