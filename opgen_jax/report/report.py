"""report.md for one run and for a folder of runs (the paper's Tables I and II)."""

from __future__ import annotations

import json
import os
from pathlib import Path

from opgen_jax.io import atomic_path
from opgen_jax.report.tables import markdown_table, results_table, timings_table

__all__ = ["write_run_report", "write_table_report", "collect_results"]


def _rel(p: Path, root: Path) -> str:
    return os.path.relpath(p, root)


def write_run_report(run_dir: str | os.PathLike) -> Path:
    """Writes `<run>/report/report.md`: timings, success table, generation metrics, pictures."""
    root = Path(run_dir)
    out = root / "report" / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"# Run report: {root.name}", ""]
    cfg = root / "config.yaml"
    res_path = root / "eval" / "results.json"
    if res_path.exists():
        res = json.loads(res_path.read_text())
        lines += ["## Closed-loop success (visual simulator)", "",
                  "Success: the EEF within 1 cm of the bottleneck when the policy commands the skill. "
                  "Intervals are 95% Wilson score intervals. 'physical': the skill replayed in MuJoCo "
                  "from where the policy stopped achieved the task.", "", results_table([res]), ""]
    timings = root / "timings.json"
    if timings.exists():
        lines += ["## Computing statistics", "", timings_table(json.loads(timings.read_text())), ""]
    gm = root / "generation" / "metrics.json"
    if gm.exists():
        m = json.loads(gm.read_text())
        rows = [(k, f"{m[k]:.3f}") for k in ("psnr", "ssim", "ssim_object") if isinstance(m.get(k), (int, float))]
        if "ssim_by_azimuth" in m:
            rows.append(("ssim by azimuth (0° = demo view)", ", ".join(f"{v:.2f}" for v in m["ssim_by_azimuth"])))
        if "mesh" in m:
            rows += [(f"mesh {k}", v if not isinstance(v, float) else f"{v:.4f}") for k, v in m["mesh"].items()]
        lines += ["## Generated views", "", markdown_table(("metric", "value"), rows, align="ll"), ""]
    st = root / "atg" / "stats.json"
    if st.exists():
        s = json.loads(st.read_text())
        rows = [(k, f"{v:.4g}" if isinstance(v, float) else v) for k, v in s.items() if not isinstance(v, (list, dict))]
        lines += ["## Anchored trajectory generation", "", markdown_table(("statistic", "value"), rows, align="ll"), ""]
    for title, pic in (("Demonstration", "demo/contact_sheet.png"), ("Trajectories", "atg/trajectories.png"),
                       ("Augmented samples", "dataset/contact_sheet.png"), ("Rendering grid", "generation/grid.png")):
        if (root / pic).exists():
            lines += [f"## {title}", "", f"![{title}]({_rel(root / pic, out.parent)})", ""]
    if cfg.exists():
        lines += ["## Config", "", "```yaml", cfg.read_text().rstrip(), "```", ""]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(lines))
    return out


def collect_results(runs_dir: str | os.PathLike) -> list[dict]:
    """Every `eval/results.json` below `runs_dir`."""
    return [json.loads(p.read_text()) for p in sorted(Path(runs_dir).rglob("eval/results.json"))]


def write_table_report(runs_dir: str | os.PathLike) -> Path:
    """Writes `<runs_dir>/report.md` with one row per run (Tables I/II are grouped views of it)."""
    root = Path(runs_dir)
    results = collect_results(root)
    out = root / "report.md"
    lines = [f"# Results: {root}", "", f"{len(results)} runs.", "", results_table(results), ""]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(lines))
    return out
