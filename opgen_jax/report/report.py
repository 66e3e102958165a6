"""report.md for one run and for a folder of runs (the paper's Tables I and II, Fig. 5, Fig. 6, videos)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from opgen_jax.errors import OpgenError
from opgen_jax.evaluate.config import SIMULATORS
from opgen_jax.io import atomic_path
from opgen_jax.report.atg_stats import atg_stats_section
from opgen_jax.report.runs import (
    SCAN_VIEWS_PER_S,
    collect_results,
    collection_seconds,
    demo_stage_seconds,
    mean_by_column,
    scan_runs,
)
from opgen_jax.report.tables import (
    METHOD_ORDER,
    SETS,
    markdown_table,
    results_table,
    table1,
    table2,
    timings_table,
    total_table,
)
from opgen_jax.rundir import ARTEFACTS, eval_paths

SIMULATOR_NAMES = {"gt": "ground-truth renderer", "nerf": "full-scan radiance field",
                   "train": "the policy's own training renderer (a diagnostic, not a result)"}

__all__ = ["write_run_report", "write_table_report", "collect_results", "scan_runs", "collection_seconds",
           "GRID_GENERATORS", "SCAN_VIEWS_PER_S", "grid_viewpoints"]

# Rows of the rendering grid (paper Fig. 5), by generator, with the method they stand for.
# (Short: rendering_grid's name column is 90 px wide.)
GRID_GENERATORS = {"scan": "UB", "hull": "OP-Gen", "partial": "SPARTN", "pcd": "OP-PCD"}
# Viewpoints of the rendering grid: azimuth offsets from the demo's side (0 = the demo's view).
GRID_AZIMUTHS_DEG = (0.0, 45.0, 90.0, 180.0, 270.0)


def _rel(p: Path, root: Path) -> str:
    return os.path.relpath(p, root)


def write_run_report(run_dir: str | os.PathLike, *, videos: int = 2) -> Path:
    """Writes `<run>/report/report.md`: timings, success table, where the rollouts stopped
    (`report/stops.png`), generation metrics, pictures, and links to the rollout videos under
    `<run>/report/videos/`.

    Args:
      run_dir: the run folder.
      videos: videos per start set made from the rollouts the evaluation recorded
        (eval/rollouts.npz), where there are any; 0 for none (existing videos are still linked).
    """
    root = Path(run_dir)
    out = root / "report" / "report.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    lines = [f"# Run report: {root.name}", ""]
    if videos > 0 and (root / ARTEFACTS["rollouts"]).exists():
        from opgen_jax.report.video import rollout_videos

        try:
            rollout_videos(root, root / ARTEFACTS["videos"], n_rollouts=videos, which=SETS)
        except Exception as e:  # a video never sinks the report
            lines += [f"(rollout videos not made: {type(e).__name__}: {e})", ""]
    cfg = root / "config.yaml"
    shown = []
    for sim in SIMULATORS:  # eval/ (GT renderer), eval_nerf/ (the paper's full-scan field)
        res_path = root / eval_paths(sim)[0]
        if not res_path.exists():
            continue
        res = None
        try:
            res = json.loads(res_path.read_text())
            table = results_table([res])
            which = res.get("simulator", sim)
            sim_name = SIMULATOR_NAMES.get(which, str(which))
            if which == "nerf" and (root / ARTEFACTS["sim_metrics"]).exists():
                psnr = json.loads((root / ARTEFACTS["sim_metrics"]).read_text()).get("psnr_demo_frames")
                if isinstance(psnr, (int, float)):
                    sim_name += f", {psnr:.1f} dB PSNR on the demo frames"
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            table, sim_name = f"({eval_paths(sim)[0]} unreadable: {type(e).__name__}: {e})", "?"
            res = None
        lines += [f"## Closed-loop success (visual simulator: {sim_name})", "",
                  "Success: the EEF within 1 cm of the bottleneck when the policy commands the skill. "
                  "Intervals are 95% Wilson score intervals. 'physical': the skill replayed in MuJoCo "
                  "from where the policy stopped achieved the task.", "", table, ""]
        lines += _stops_section(root, res if isinstance(res, dict) else None, out.parent, True, sim,
                                label_line=not shown)
        shown.append(sim)
    if not shown:
        lines += _stops_section(root, None, out.parent, False, "gt")
    timings = root / "timings.json"
    if timings.exists():
        lines += ["## Computing statistics", "", timings_table(json.loads(timings.read_text())), ""]
    gm = root / "generation" / "metrics.json"
    if gm.exists():
        m = json.loads(gm.read_text())
        rows = [(k, f"{m[k]:.3f}") for k in ("psnr", "ssim", "ssim_object", "ssim_object_opposite")
                if isinstance(m.get(k), (int, float))]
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
        lines += atg_stats_section(root)
    for title, pic in (("Demonstration", "demo/contact_sheet.png"), ("Trajectories", "atg/trajectories.png"),
                       ("Augmented samples", "dataset/contact_sheet.png"), ("Rendering grid", "generation/grid.png")):
        if (root / pic).exists():
            lines += [f"## {title}", "", f"![{title}]({_rel(root / pic, out.parent)})", ""]
    made = sorted((root / ARTEFACTS["videos"]).glob("*.mp4"))
    if made:
        lines += ["## Rollout videos", ""] + [f"- [{v.name}]({_rel(v, out.parent)})" for v in made] + [""]
    if cfg.exists():
        lines += ["## Config", "", "```yaml", cfg.read_text().rstrip(), "```", ""]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(lines))
    return out


STOPS_TEXT = ("To-go distance (EEF to bottleneck) where the policy commanded the skill; the paper's success "
              "is under 1 cm (dashed line). Distances are of the rollouts that closed; shares are of all "
              "rollouts (one that never closed, stopped by the step limit, is within no distance), so "
              "'< 1 cm' is the success rate.")


def _dataset_label_line(root: Path) -> list[str]:
    """The dataset's measured label onset and pose spacing (dataset/summary.json), where recorded."""
    try:
        s = json.loads((root / "dataset" / "summary.json").read_text())
        on, sp = s["label_onset_m"], s["near_spacing_mm"]
        if on["median"] is None:
            return [f"Dataset labels: no trajectory's gripper label turns on ({on['never']} trajectories).", ""]
        n = on["episodes"]
        text = (f"Dataset labels: a trajectory's gripper label first turns on a median {100 * on['median']:.2f} cm "
                f"from the bottleneck (min {100 * on['min']:.2f}, max {100 * on['max']:.2f}; {n} "
                f"trajector{'y' if n == 1 else 'ies'}")
        text += f", {on['never']} never)" if on["never"] else ")"
        if sp["median"] is not None:
            text += (f"; poses within {100 * sp['radius_m']:g} cm of it are a median {sp['median']:.2f} mm apart "
                     f"(max {sp['max']:.2f} mm)")
        extra = s.get("densified")
        if extra is not None:
            text += f"; densified: {extra if isinstance(extra, str) else f'{extra} poses added'}"
        return [text + ".", ""]
    except (OSError, ValueError, KeyError, TypeError):  # absent, or written before the measurement
        return []


def _stops_section(root: Path, res: dict | None, report_dir: Path, results_exist: bool, sim: str = "gt",
                   *, label_line: bool = True) -> list[str]:
    """"Where rollouts stop" in simulator `sim`: the histogram of the to-go distances at the close
    command per start set, their summary table, and (`label_line`) the dataset's label onset; a
    note where the results cannot give them."""
    from opgen_jax.report.stops import (
        plot_stop_distances,
        plot_stop_geometry,
        stop_summaries,
        stop_table,
        stops_note,
    )

    label = _dataset_label_line(root) if label_line else []
    lines = ["## Where rollouts stop" + ("" if sim == "gt" else f" ({SIMULATOR_NAMES.get(sim, sim)})"), ""]
    note = f"{eval_paths(sim)[0]} unreadable (above)" if res is None and results_exist else stops_note(res)
    if note is not None:
        return lines + [f"({note})", ""] + label
    try:
        summ = stop_summaries(res)
    except (OpgenError, ValueError, TypeError) as e:  # malformed per-rollout lists: a note, not a crash
        return lines + [f"(stop distances unreadable: {type(e).__name__}: {e})", ""] + label
    lines += [STOPS_TEXT, "", stop_table([([w], summ[w]) for w in SETS if w in summ]), ""]
    try:
        png = plot_stop_distances({root.name: res}, report_dir / ("stops.png" if sim == "gt" else f"stops_{sim}.png"))
        lines += [f"![Where rollouts stop]({_rel(png, report_dir)})", ""]
    except Exception as e:  # a figure never sinks the report
        lines += [f"(stop histogram not drawn: {type(e).__name__}: {e})", ""]
    try:  # results since session 10: the stops in the bottleneck's frame and the rotation on the way in
        png = plot_stop_geometry(res, report_dir / ("stops_geometry.png" if sim == "gt" else f"stops_geometry_{sim}.png"))
        if png is not None:
            lines += [f"![Where the stops are, and how the rollouts were turned]({_rel(png, report_dir)})", ""]
    except Exception as e:  # a figure never sinks the report
        lines += [f"(stop geometry not drawn: {type(e).__name__}: {e})", ""]
    return lines + label


def grid_viewpoints(demo):
    """The rendering grid's cameras: `GRID_AZIMUTHS_DEG` from the demo's mean azimuth, at the median
    radius and elevation of the demo's motion-phase cameras, looking at the object centre.

    Returns:
      `Cameras` with `len(GRID_AZIMUTHS_DEG)` poses and the demo's intrinsics.
    """
    from opgen_jax.generation.spiral import cameras_on_sphere, mean_azimuth_deg

    c = np.asarray(demo.object_center, np.float64)
    cam = np.asarray(demo.cam_poses, np.float64)[: max(1, int(demo.bottleneck_index))]
    rel = cam[:, 4:7] - c
    dist = np.linalg.norm(rel, axis=1)
    elev = float(np.median(np.arcsin(np.clip(rel[:, 2] / dist, -1, 1))))
    az = np.deg2rad(mean_azimuth_deg(cam, c)) + np.deg2rad(np.asarray(GRID_AZIMUTHS_DEG))
    return cameras_on_sphere(c, float(np.median(dist)), az, np.full_like(az, elev), demo.intrinsics)


def _rendering_grid(task: str, runs: list[dict], path: Path) -> Path | None:
    """Fig. 5 for one task: GT | UB (scan) | OP-Gen (hull) | SPARTN (partial) | OP-PCD (pcd), the
    rows present, at 5 viewpoints on the demo's radius and elevation (`GRID_AZIMUTHS_DEG`).

    Each generator row shows, per viewpoint, the stored generated view (generation/views.npz)
    nearest in direction; the GT row renders the true object there. All rows are segmented by
    their masks.
    """
    from opgen_jax.demo import segment_object
    from opgen_jax.generation import load_views
    from opgen_jax.generation.protocol import nearest_views
    from opgen_jax.report.figures import rendering_grid
    from opgen_jax.rundir import open_run

    by_gen: dict = {}
    for r in runs:
        g = r["results"].get("generator")
        if g and g not in by_gen and (r["path"] / "generation" / "views.npz").exists():
            by_gen[g] = r
    gens = [g for g in GRID_GENERATORS if g in by_gen] + sorted(g for g in by_gen if g not in GRID_GENERATORS)
    if not gens:
        return None
    ref = open_run(by_gen[gens[0]]["path"])
    demo = ref.demo
    c = np.asarray(demo.object_center, np.float64)
    targets = grid_viewpoints(demo)
    rows = {}
    try:  # the true object as the run's stages built it, through the renderer they share
        from opgen_jax.renderers import gt_segmented_renderer

        images, _ = gt_segmented_renderer(ref.task.mesh, ref.device, with_masks=True)(targets)
        rows["GT"] = np.asarray(images)
    except Exception:  # no GT row is better than no grid (e.g. a custom mesh that moved)
        pass
    for g in gens:
        v = nearest_views(load_views(by_gen[g]["path"] / "generation" / "views.npz"), targets, c)
        # segmented by each view's own mask, as the GT row: the objects are compared, not backgrounds
        rows[GRID_GENERATORS.get(g, g)] = segment_object(np.asarray(v.images, np.uint8), np.asarray(v.masks))
    shapes = {v.shape for v in rows.values()}
    if len(shapes) != 1:
        return None
    labels = [f"az {a:+.0f}" for a in GRID_AZIMUTHS_DEG]
    rendering_grid(rows, column_labels=labels, title=f"{task}: renders at novel views (0 = demo side)", path=path)
    return path


def _stops_table_section(runs: list[dict], assets: Path | None, root: Path, notes: list[str]) -> list[str]:
    """"Where rollouts stop" for a folder of runs: the summary per run and start set, and one figure
    comparing them (the share closed within x cm), in `assets` (None: no figure)."""
    from opgen_jax.report.stops import plot_stop_cdf, stop_summaries, stop_table, stops_note

    rows, have, lacking = [], {}, []
    for r in runs:
        if stops_note(r["results"]) is not None:
            lacking.append(r["name"])
            continue
        try:
            summ = stop_summaries(r["results"])
        except (OpgenError, ValueError, TypeError) as e:  # malformed per-rollout lists
            notes.append(f"stop distances of {r['name']} unreadable: {type(e).__name__}: {e}")
            continue
        have[r["name"]] = r["results"]
        rows += [([r["name"], w], summ[w]) for w in SETS if w in summ]
    lines = ["## Where rollouts stop", ""]
    if not have:
        return lines + ["(no run has per-rollout distances in its eval/results.json; re-run `opgen eval`)", ""]
    lines += [STOPS_TEXT, "", stop_table(rows, first=("run", "starts")), ""]
    if lacking:
        lines += [f"Without per-rollout distances (results written before them): {', '.join(lacking)}.", ""]
    if assets is not None:
        try:
            png = plot_stop_cdf(have, assets / "stops_cdf.png")
            lines += ["Share of each run's rollouts that closed within x cm (the height at the dashed 1 cm line "
                      "is the success rate).", "", f"![Where rollouts stop]({_rel(png, root)})", ""]
        except Exception as e:  # a figure never sinks the tables
            notes.append(f"stop-distance figure not drawn: {type(e).__name__}: {e}")
    return lines


def write_table_report(
    runs_dir: str | os.PathLike,
    *,
    figures: bool = True,
    videos: int = 3,
    rollouts_per_video: int = 2,
    video_sets: tuple[str, ...] = ("omni",),
) -> Path:
    """Writes `<runs_dir>/report.md`: the paper's Table I and II, where the rollouts stopped, Fig. 6
    and Fig. 5, rollout videos.

    Args:
      runs_dir: a folder of run directories (a sweep's output; nested folders are searched).
      figures: draw the SSIM-vs-success scatter, the stop-distance comparison and the rendering
        grids (PNG, `<runs_dir>/report/`).
      videos: at most this many runs (OP-Gen first, then UB, then the others) get rollout videos,
        of the rollouts their evaluation recorded (eval/rollouts.npz); 0 for none.
      rollouts_per_video: rollouts (one MP4 each) per chosen run and start set.
      video_sets: start sets of the videos.

    Returns:
      The path of report.md. Runs with missing or invalid results are listed as skipped; a
      figure or a video that cannot be made is noted, never fatal.
    """
    root = Path(runs_dir)
    runs, skipped = scan_runs(root)
    results = [r["results"] for r in runs]
    out = root / "report.md"
    assets = root / "report"
    lines = [f"# Results: {root.name}", "", f"{len(runs)} runs read, {len(skipped)} skipped.", ""]
    coll = mean_by_column(runs, collection_seconds)
    stage = mean_by_column(runs, demo_stage_seconds)
    sims = [m for m in SIMULATORS if any(r["simulator"] == m for r in runs)] or ["gt"]
    for sim in sims:
        res_sim = [r["results"] for r in runs if r["simulator"] == sim]
        where = "" if len(sims) == 1 else f" — simulator: {SIMULATOR_NAMES[sim]}"
        lines += [f"## Table I: success from Narrow and Omni starts{where}", "",
                  "Success % of closed-loop rollouts in the visual simulator (the EEF within 1 cm of the "
                  "bottleneck when the policy commands the skill), `sr [95% Wilson interval] successes/n`. "
                  "Each cell pools the runs (seeds) of a task and method: successes and n are summed and "
                  "the interval is recomputed from the sums. **Average** pools all tasks of a column "
                  "(the mean over tasks when every task has the same n); † marks a column missing some tasks. "
                  "OP-Gen runs with a generator other than the default `hull` get their own column; ATG "
                  "ablation variants are in Table II only. – : no runs.", "",
                  table1(res_sim, coll, stage), "",
                  "*Data collection time*: robot time of the one demonstration (frames / fps), averaged over "
                  "the column's runs; for UB plus the full scan, estimated at "
                  f"{SCAN_VIEWS_PER_S} views/s (the paper's 90 s for UB against 10 s for a demonstration, i.e. "
                  "~80 s for ~600 views). *Demo stage, compute*: wall-clock seconds of the scripted demo stage.", "",
                  "### Narrow and Omni together (the paper's Total Average)", "", total_table(res_sim), ""]
        lines += [f"## Table II: anchored trajectory generation variants (method op_gen){where}", "",
                  "Simulated to-go distance: EEF to bottleneck where the rollout stopped, per run the mean "
                  "over its Narrow and Omni rollouts; mean ± sample std over runs (tasks × seeds). Success: "
                  "all rollouts of the variant pooled, Wilson interval from the summed counts.", "",
                  table2(res_sim), ""]
    notes = []
    lines += _stops_table_section(runs, assets if figures else None, root, notes)
    if figures:
        from opgen_jax.report.scatter import plot_ssim_vs_success, ssim_success_points

        try:
            pts = ssim_success_points([r for r in runs if r["simulator"] == sims[0]])
            p = plot_ssim_vs_success(pts, assets / "ssim_vs_success.png")
            lines += ["## Fig. 6: SSIM vs success", "",
                      f"{len(pts)} runs with generation metrics. x: object-masked SSIM of the generated object "
                      "rendered along the GT scan (circles: all views; triangles: the side opposite the demo).", "",
                      f"![SSIM vs success]({_rel(p, root)})", ""]
        except Exception as e:  # a figure never sinks the tables
            notes.append(f"SSIM scatter not drawn: {type(e).__name__}: {e}")
        grids = []
        for task in sorted({r["results"]["task"] for r in runs}):
            try:
                g = _rendering_grid(task, [r for r in runs if r["results"]["task"] == task],
                                    assets / f"rendering_grid_{task}.png")
                if g is not None:
                    grids.append((task, g))
            except Exception as e:
                notes.append(f"rendering grid of {task} not drawn: {type(e).__name__}: {e}")
        if grids:
            lines += ["## Fig. 5: renders at novel views", "",
                      "Rows: GT (the true object rendered at the viewpoint), then per method its generator's stored "
                      "view (generation/views.npz) nearest in direction to the viewpoint, segmented by its mask: "
                      "UB = scan, OP-Gen = hull, SPARTN = partial (the demo frames "
                      "themselves, so it repeats them), OP-PCD = pcd; other generators get a row of their own name. "
                      "Columns: azimuth from the demo's side.", ""]
            lines += [f"![{t}]({_rel(g, root)})\n" for t, g in grids]
    if videos > 0:
        from opgen_jax.report.video import rollout_videos

        prio = {m: i for i, m in enumerate(("op_gen", "ub") + tuple(m for m in METHOD_ORDER if m not in ("op_gen", "ub")))}
        cands = sorted((r for r in runs if r["eval_folder"] == "eval"  # a run once, its eval/ rollouts
                        and (r["path"] / ARTEFACTS["rollouts"]).exists()),
                       key=lambda r: (prio.get(r["results"]["method"], 99), r["name"]))
        made = []
        for r in cands[:videos]:
            try:
                made += [(r["name"], v) for v in rollout_videos(r["path"], assets / "videos", n_rollouts=rollouts_per_video,
                                                                 which=video_sets)]
            except Exception as e:
                notes.append(f"videos of {r['name']} not made: {type(e).__name__}: {e}")
        if made:
            lines += ["## Rollout videos", "", "Rollouts of the runs' evaluations, in their simulators, as "
                      "recorded (eval/rollouts.npz); frames labelled with the step and the to-go distance.", ""]
            lines += [f"- {n}: [{v.name}]({_rel(v, root)})" for n, v in made] + [""]
    if skipped:
        lines += ["## Skipped runs", "", markdown_table(("run", "reason"), skipped, align="ll"), ""]
    if notes:
        lines += ["## Notes", ""] + [f"- {n}" for n in notes] + [""]
    lines += ["## All runs", "", results_table(results, names=[r["name"] for r in runs]), ""]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(lines))
    return out
