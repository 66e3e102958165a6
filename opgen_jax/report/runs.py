"""Finding the runs below a folder and reading what the tables need: results, metrics, data-collection time."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from opgen_jax.evaluate.config import SIMULATORS
from opgen_jax.report.tables import SETS, table1_column
from opgen_jax.rundir import ARTEFACTS, eval_folder, eval_paths

__all__ = ["collect_results", "scan_runs", "collection_seconds", "demo_stage_seconds", "mean_by_column",
           "mark_settings", "SCAN_VIEWS_PER_S"]

# The Upper Bound's extra data: a full scan. The paper gives 90 s of data collection for UB against
# 10 s for a demonstration (Table I), i.e. ~80 s for a ~600-view scan: ~7.5 views per second.
SCAN_VIEWS_PER_S = 7.5
EVAL_FOLDERS = tuple(eval_folder(s) for s in SIMULATORS)
# Configuration keys that never keep two runs of a column apart: where and with which seed a run
# was made, and the evaluation's bookkeeping (the simulator has tables of its own, and `opgen eval
# eval.simulator=nerf` rewrites config.yaml; other start seeds and counts pool like seeds). What
# changes the criterion (eval.success_radius, eval.max_steps, ...) does keep runs apart.
SETTING_IGNORED = ("run_dir", "seed", "device", "demo_file", "dataset", "policy.group", "hydra", "eval.simulator",
                   "eval.seed", "eval.n_starts", "eval.record_trajectory", "eval.device", "eval.physics.threads")


def _rel(p: Path, root: Path) -> str:
    return os.path.relpath(p, root)


def collect_results(runs_dir: str | os.PathLike) -> list[dict]:
    """Every readable, valid `eval/results.json` below `runs_dir` (see `scan_runs` for the rest)."""
    return [r["results"] for r in scan_runs(runs_dir)[0]]


def _validate(res) -> str | None:
    """Why `res` cannot enter the tables, or None."""
    if not isinstance(res, dict):
        return f"results.json holds a {type(res).__name__}, not an object"
    for k in ("task", "method"):
        if not isinstance(res.get(k), str):
            return f"results.json has no string field '{k}'"
    if not any(res.get(w) for w in SETS):
        return "results.json has neither 'narrow' nor 'omni'"
    for w in SETS:
        s = res.get(w)
        if s is None:
            continue
        if not isinstance(s, dict):
            return f"'{w}' is not an object"
        n, k = s.get("n"), s.get("successes")
        if not (isinstance(n, int) and isinstance(k, int)) or isinstance(n, bool) or isinstance(k, bool):
            return f"'{w}' needs integer 'n' and 'successes', got n={n!r}, successes={k!r}"
        if not 0 <= k <= n:
            return f"'{w}' has successes={k} outside [0, n={n}]"
    return None


def _run_dirs(root: Path) -> set[Path]:
    """Folders below `root` holding `eval/results.json` or `config.yaml`, following symbolic links
    (so that runs linked into one folder aggregate; `Path.rglob` follows none before Python 3.13)
    and skipping hidden folders such as hydra's `.hydra/`; a linked folder met twice is read once."""
    found, seen = set(), set()
    for dirpath, dirnames, filenames in os.walk(root, followlinks=True):
        real = os.path.realpath(dirpath)
        if real in seen:  # a second link to the same folder, or a cycle
            dirnames[:] = []
            continue
        seen.add(real)
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        d = Path(dirpath)
        if "config.yaml" in filenames:
            found.add(d)
        if d.name in EVAL_FOLDERS and "results.json" in filenames and d != root:
            found.add(d.parent)
    return found


def scan_runs(runs_dir: str | os.PathLike) -> tuple[list[dict], list[tuple[str, str]]]:
    """Finds the run directories below `runs_dir` and reads what the report needs.

    A run directory is one holding `eval/results.json`, `eval_nerf/results.json` or `config.yaml`
    (hidden folders such as hydra's `.hydra/` are ignored; symbolic links to run folders are
    followed). A run evaluated in both simulators gives two entries (the second named
    `<run> [nerf]`). Results that are missing, unreadable or invalid are skipped, with the reason.

    Returns:
      (runs, skipped): runs are dicts {path, name, results, simulator ("gt" or "nerf"),
      eval_folder (where the results were read), metrics (generation/metrics.json or None)};
      skipped are (relative path, reason).
    """
    root = Path(runs_dir)
    cands = _run_dirs(root)
    runs, skipped = [], []
    for d in sorted(cands):
        rel = _rel(d, root)
        metrics = None
        mp = d / "generation" / "metrics.json"
        if mp.exists():
            try:
                metrics = json.loads(mp.read_text())
            except (OSError, UnicodeDecodeError, ValueError):
                metrics = None  # the tables do not need it; the scatter just loses the point
        found = False
        # one entry per simulator the run was evaluated in (eval/ = GT renderer, eval_nerf/ = field)
        for sim in SIMULATORS:
            name = rel if sim == "gt" else f"{rel} [{sim}]"
            rp = d / eval_paths(sim)[0]
            if not rp.exists():
                continue
            found = True
            try:
                res = json.loads(rp.read_text())
            except (OSError, UnicodeDecodeError, ValueError) as e:
                skipped.append((name, f"{eval_paths(sim)[0]} unreadable: {type(e).__name__}: {e}"))
                continue
            why = _validate(res)
            if why:
                skipped.append((name, why))
                continue
            if sim != "gt":
                res = {**res, "simulator": sim}
            runs.append({"path": d, "name": name, "results": res, "simulator": res.get("simulator", "gt"),
                         "eval_folder": eval_folder(sim), "metrics": metrics if isinstance(metrics, dict) else None})
        if not found:
            skipped.append((rel, "no eval/results.json (unfinished run?)"))
    mark_settings(runs)
    return runs, skipped


def _flat(d, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, key + "."))
        else:
            out[key] = v
    return out


def _ignored(key: str) -> bool:
    return any(key == k or key.startswith(k + ".") for k in SETTING_IGNORED)


def _run_config(path: Path) -> dict | None:
    import yaml

    try:
        c = yaml.safe_load((path / "config.yaml").read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return None
    return {k: v for k, v in _flat(c).items() if not _ignored(k)} if isinstance(c, dict) else None


def mark_settings(runs: list[dict]) -> None:
    """Keeps the runs of one table cell apart when their configurations differ: the ladder's
    `rung=ub`, `ub_turned` and `ub_nocrop` share method and generator, so without this the tables
    would pool different experiments as if they were seeds.

    Runs that share task, method, generator (and its options) and ATG variant are compared by
    their `config.yaml` (minus `SETTING_IGNORED`); every key whose value differs between two such
    runs of one task names a setting, and each run of that method/generator/variant gets
    `results["setting"]`: its values of those keys ("policy.crop_size=64, policy.num_steps=50000"),
    which Table I and II add to the column and row names. Runs that agree get no setting, so seeds
    still pool. A run without a readable config.yaml is marked "config.yaml unreadable". Keys that
    only some runs' configs hold (an option added since an older run) are named only by their
    count on the runs that lack them (unless the runs that hold them disagree), so a column's name
    stays readable.
    """
    cfgs: dict[Path, dict | None] = {}
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        res = r["results"]
        if r["path"] not in cfgs:
            cfgs[r["path"]] = _run_config(r["path"])
        key = (res.get("method"), res.get("generator"), tuple(str(o) for o in res.get("generator_options") or ()),
               res.get("variant"))
        groups.setdefault(key, []).append(r)
    for members in groups.values():
        differing: set[str] = set()
        by_task: dict[str, list[dict]] = {}
        for r in members:
            by_task.setdefault(r["results"]["task"], []).append(r)
        for rs in by_task.values():
            known = [cfgs[r["path"]] for r in rs if cfgs[r["path"]] is not None]
            for c in known[1:]:
                differing |= {k for k in set(c) | set(known[0]) if c.get(k, "<unset>") != known[0].get(k, "<unset>")}
        if not differing:
            continue
        # a key that some runs' config.yaml lacks was added (or removed) between their commits: it is
        # named only where the runs that set it disagree; otherwise a run that lacks it counts it
        # ("3 keys not in its config.yaml"), so an older run's column name stays readable and no two
        # settings merge
        known = [cfgs[r["path"]] for r in members if cfgs[r["path"]] is not None]
        named = sorted(k for k in differing if len({repr(c[k]) for c in known if k in c}) > 1)
        for r in members:
            c = cfgs[r["path"]]
            if c is None:
                label = "config.yaml unreadable"
            else:
                parts = [f"{k}={c.get(k, '<unset>')}" for k in named]
                missing = sum(k not in c for k in differing if k not in named)
                if missing:
                    parts.append(f"{missing} key{'s' * (missing > 1)} not in its config.yaml")
                label = ", ".join(parts)
            if label:
                r["results"] = {**r["results"], "setting": label}


def _demo_seconds(run: Path) -> float | None:
    """Robot time of the demonstration: frames / fps, from `demo/demo.zarr`."""
    p = run / ARTEFACTS["demo"]
    if not p.exists():
        return None
    try:
        import zarr

        g = zarr.open_group(str(p), mode="r")
        frames = int(np.asarray(g["meta"]["episode_ends"][...])[-1])
        return frames / float(g.attrs.get("fps", 20.0))
    except Exception:  # a broken store only costs this cell
        return None


def _scan_views(run: Path) -> int | None:
    """Views of the UB's full scan: `generation/views.npz`, else the config's scan size."""
    p = run / ARTEFACTS["views"]
    try:
        if p.exists():
            with np.load(p, allow_pickle=False) as z:
                return int(z["poses"].shape[0])
        from opgen_jax.rundir import load_config

        scan = load_config(run).generator.scan
        return int(scan.n_rings) * int(scan.per_ring)
    except Exception:
        return None


def collection_seconds(run: dict) -> float | None:
    """Data collection time of a run (Table I's last row), seconds of robot time.

    The demonstration's duration (frames / fps) for every method; the Upper Bound adds its full
    scan at `SCAN_VIEWS_PER_S` views per second (the paper's 90 s vs 10 s).
    """
    d = _demo_seconds(run["path"])
    if d is None:
        return None
    if run["results"]["method"] == "ub":
        v = _scan_views(run["path"])
        if v is None:
            return None
        d += v / SCAN_VIEWS_PER_S
    return d


def demo_stage_seconds(run: dict) -> float | None:
    st = ((run["results"].get("timings") or {}).get("stages") or {}).get("demo")
    if isinstance(st, (int, float)):
        return float(st)
    tp = run["path"] / "timings.json"
    try:
        v = json.loads(tp.read_text()).get("demo") if tp.exists() else None
    except (OSError, ValueError):
        v = None
    return float(v) if isinstance(v, (int, float)) else None


def mean_by_column(runs: list[dict], fn) -> dict:
    vals: dict = {}
    for r in runs:
        c = table1_column(r["results"])
        v = fn(r)
        if c is not None and v is not None:
            vals.setdefault(c, []).append(v)
    return {c: float(np.mean(v)) for c, v in vals.items()}
