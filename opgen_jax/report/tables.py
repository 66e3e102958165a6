"""Plain-text and Markdown tables: stage timings, success rates, the paper's Tables I and II."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["markdown_table", "timings_table", "results_table", "format_sr", "wilson_cell", "table1", "table2",
           "total_table", "pooled", "run_distance", "table1_column", "METHOD_ORDER", "VARIANT_ORDER"]

STAGE_ORDER = ("demo", "generate", "atg", "dataset", "policy", "simfield", "eval", "eval_nerf", "report")
STAGE_NAMES = {
    "demo": "data collection (scripted demo)",
    "generate": "3D generation (views + field + mesh)",
    "atg": "anchored trajectory generation",
    "dataset": "rendering + labelling",
    "policy": "policy training",
    "simfield": "simulator field (full GT scan, eval.simulator=nerf)",
    "eval": "closed-loop evaluation",
    "eval_nerf": "closed-loop evaluation (full-scan field simulator)",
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


def results_table(results: Sequence[dict], names: Sequence[str] | None = None) -> str:
    """One row per run: success (Wilson 95% interval), to-go distance, collisions, physics; with a
    simulator column when the results come from more than one simulator, and a leading run column
    when `names` (one per result) is given, so two runs of one method can be told apart."""
    if names is not None and len(names) != len(results):
        raise ValueError(f"results_table: {len(names)} names for {len(results)} results")
    sims = {r.get("simulator", "gt") for r in results}
    rows = []
    for i, r in enumerate(results):
        for which in ("narrow", "omni"):
            s = r.get(which)
            if not s:
                continue
            phys = s.get("physical_successes")
            rows.append(((names[i],) if names is not None else ()) + (r.get("task"), r.get("method"), r.get("variant"))
                        + ((r.get("simulator", "gt"),) if len(sims) > 1 else ())
                        + (which, f"{s['successes']}/{s['n']}",
                           format_sr(s), f"{100 * s['dist_mean']:.1f} cm", s.get("collisions", ""),
                           "" if phys is None else f"{phys}/{s['n']}"))
    extra = ("simulator",) if len(sims) > 1 else ()
    lead = ("run",) if names is not None else ()
    return markdown_table(lead + ("task", "method", "variant") + extra + ("starts", "successes", "success [95% CI]",
                          "to-go", "collisions", "physical"), rows,
                          align="l" * len(lead) + "lll" + "l" * len(extra) + "llrrrr")


# --- the paper's Tables I and II, aggregated over runs ----------------------------------------

# Table I's columns in the paper's order, with its names.
METHOD_ORDER = ("no_aug", "ggmp", "op_pcd", "spartn", "op_gen", "ub")
METHOD_NAMES = {"no_aug": "No Aug", "ggmp": "GGMP", "op_pcd": "OP-PCD", "spartn": "SPARTN",
                "op_gen": "OP-Gen (ours)", "ub": "UB"}
# Table II's rows.
VARIANT_ORDER = ("op", "no_vrf", "mp_only", "mp_vrf", "linear")
VARIANT_NAMES = {"op": "OP-Gen (ours)", "no_vrf": "w/o VRF", "mp_only": "MP only", "mp_vrf": "MP + VRF",
                 "linear": "Linear"}
# The paper's task order (Table I); other tasks follow alphabetically.
TASK_ORDER = ("drill", "mug", "plane", "coffee_pot", "bin", "fryer")
# OP-Gen's default generator: op_gen runs with another generator get their own Table I column.
DEFAULT_GENERATOR = "hull"
# Methods that plan no trajectories: their `variant` field means nothing.
NO_ATG_METHODS = ("no_aug", "ggmp")
MISSING = "–"
SETS = ("narrow", "omni")


def wilson_cell(successes: int, n: int) -> str:
    """`sr [lo, hi] k/n` in percent with one decimal, the interval recomputed from the counts; "–" for n = 0."""
    from opgen_jax.evaluate.metrics import wilson_interval

    if n <= 0:
        return MISSING
    lo, hi = wilson_interval(int(successes), int(n))
    return f"{100 * successes / n:.1f} [{100 * lo:.1f}, {100 * hi:.1f}] {successes}/{n}"


def task_sort_key(task: str):
    return (TASK_ORDER.index(task), "") if task in TASK_ORDER else (len(TASK_ORDER), task)


def table1_column(r: dict) -> tuple[str, str | None] | None:
    """Table I's column of a run: (method, generator or None), or None when the run belongs to
    no Table I column (an ATG ablation variant other than `op`, an unknown method)."""
    method = r.get("method")
    if method not in METHOD_ORDER:
        return None
    if method not in NO_ATG_METHODS and r.get("variant") not in (None, "op"):
        return None
    gen = r.get("generator")
    options = [str(o) for o in (r.get("generator_options") or [])]
    label = None
    if method == "op_gen" and options:  # e.g. the hull with view texture: "hull+view_texture"
        label = "+".join([gen or DEFAULT_GENERATOR, *options])
    elif method == "op_gen" and gen not in (None, DEFAULT_GENERATOR):
        label = gen
    if r.get("setting"):  # runs of one method whose configs differ (`runs.mark_settings`)
        label = f"{label}: {r['setting']}" if label else r["setting"]
    return (method, label)


def column_name(col: tuple[str, str | None]) -> str:
    method, label = col
    if label is None:
        return METHOD_NAMES[method]
    return f"{'OP-Gen' if method == 'op_gen' else METHOD_NAMES[method]} [{label}]"


def _column_order(cols) -> list:
    def key(c):
        return (METHOD_ORDER.index(c[0]), c[1] is not None, c[1] or "")

    return sorted(set(cols), key=key)


def pooled(results: list[dict], which: str) -> tuple[int, int]:
    """(sum of successes, sum of n) of start set `which` over runs (seeds, tasks) that have it."""
    k = n = 0
    for r in results:
        s = r.get(which)
        if s:
            k += int(s["successes"])
            n += int(s["n"])
    return k, n


def table1(results: list[dict], collection_s: dict | None = None, demo_stage_s: dict | None = None) -> str:
    """The paper's Table I: rows = tasks, columns = Narrow and Omni x methods.

    Each cell pools the runs (seeds) of its task and method: successes and trials are summed and
    the 95% Wilson interval is recomputed from the sums. The "Average" row pools every task of the
    column (equal to the mean over tasks when all tasks have the same number of rollouts, as in the
    paper); "†" marks a column that lacks some tasks.

    Args:
      results: `eval/results.json` dicts (already validated).
      collection_s: column -> data-collection time (s) for the time row; None leaves it out.
      demo_stage_s: column -> mean compute seconds of the demo stage; None leaves the row out.

    Returns:
      Markdown.
    """
    by_col: dict = {}
    for r in results:
        c = table1_column(r)
        if c is not None:
            by_col.setdefault(c, []).append(r)
    cols = _column_order(by_col)
    tasks = sorted({r["task"] for rs in by_col.values() for r in rs}, key=task_sort_key)
    header = ["task"] + [f"{w.capitalize()}: {column_name(c)}" for w in SETS for c in cols]
    rows = []
    for t in tasks:
        row = [t]
        for w in SETS:
            for c in cols:
                row.append(wilson_cell(*pooled([r for r in by_col[c] if r["task"] == t], w)))
        rows.append(row)
    avg = ["**Average**"]
    for w in SETS:
        for c in cols:
            have = {r["task"] for r in by_col[c] if r.get(w)}
            cell = wilson_cell(*pooled(by_col[c], w))
            avg.append(cell + (" †" if cell != MISSING and have != set(tasks) else ""))
    rows.append(avg)
    if collection_s is not None:
        rows.append(["data collection time (s)"] + [_fmt_s(collection_s.get(c)) for _ in SETS for c in cols])
    if demo_stage_s is not None:
        rows.append(["demo stage, compute (s)"] + [_fmt_s(demo_stage_s.get(c)) for _ in SETS for c in cols])
    return markdown_table(header, rows, align="l" + "r" * (len(header) - 1))


def total_table(results: list[dict]) -> str:
    """Per Table I column: Narrow and Omni pooled over every task (the paper's "Total Average")."""
    by_col: dict = {}
    for r in results:
        c = table1_column(r)
        if c is not None:
            by_col.setdefault(c, []).append(r)
    rows = []
    for c in _column_order(by_col):
        k = n = 0
        for w in SETS:
            kw, nw = pooled(by_col[c], w)
            k, n = k + kw, n + nw
        rows.append((column_name(c), wilson_cell(k, n), len(by_col[c]), len({r["task"] for r in by_col[c]})))
    return markdown_table(("method", "total success % [95% Wilson] k/n", "runs", "tasks"), rows, align="lrrr")


def run_distance(r: dict) -> float | None:
    """A run's simulated to-go distance (m): the rollout-weighted mean of its sets' `dist_mean`."""
    num = den = 0.0
    for w in SETS:
        s = r.get(w)
        if s and s.get("n") and isinstance(s.get("dist_mean"), (int, float)) and s["dist_mean"] == s["dist_mean"]:
            num += float(s["dist_mean"]) * int(s["n"])
            den += int(s["n"])
    return num / den if den else None


def table2(results: list[dict]) -> str:
    """The paper's Table II: ATG variants of op_gen runs, averaged over tasks.

    Columns: simulated to-go distance (cm; mean ± sample std over runs, each run's distance the
    rollout-weighted mean over its Narrow and Omni sets), simulated success (Narrow and Omni
    pooled over all runs: summed counts, Wilson interval from the sums), and each set apart.
    """
    import numpy as np

    by_var: dict = {}
    for r in results:
        if r.get("method") == "op_gen" and r.get("variant") is not None:
            by_var.setdefault((r["variant"], r.get("setting") or ""), []).append(r)
    # the paper's rows always (empty ones show "–"), then each differing setting beside its variant
    keys = sorted(set(by_var) | {(v, "") for v in VARIANT_ORDER},
                  key=lambda k: (VARIANT_ORDER.index(k[0]) if k[0] in VARIANT_ORDER else len(VARIANT_ORDER), k))
    rows = []
    for v, setting in keys:
        rs = by_var.get((v, setting), [])
        if not rs and any(k[0] == v and k[1] for k in by_var):
            continue  # the variant ran, only with settings of its own
        d = np.array([x for x in (run_distance(r) for r in rs) if x is not None], np.float64) * 100.0
        if len(d) == 0:
            dist = MISSING
        elif len(d) == 1:
            dist = f"{d[0]:.2f}"
        else:
            dist = f"{d.mean():.2f} ± {d.std(ddof=1):.2f}"
        kn, nn = pooled(rs, "narrow")
        ko, no = pooled(rs, "omni")
        name = VARIANT_NAMES.get(v, v) + (f" [{setting}]" if setting else "")
        rows.append((name, dist, wilson_cell(kn + ko, nn + no), wilson_cell(kn, nn),
                     wilson_cell(ko, no), len(rs), len({r["task"] for r in rs})))
    return markdown_table(("variant", "sim. to-go distance (cm)", "sim. success % [95% Wilson] k/n",
                           "Narrow", "Omni", "runs", "tasks"), rows, align="lrrrrrr")


def _fmt_s(x) -> str:
    return MISSING if x is None else f"{x:.1f}"
