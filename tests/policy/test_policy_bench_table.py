"""The grouped benchmark's table: rows read back from its files and logs, and the peak memory shown
as a bound where the process's running maximum did not grow (JAX cannot reset it)."""

import json

from opgen_jax.bench.policy_bench import group_markdown, peak_cells, rows_from_files

GiB = 2**30


def _row(dtype, M, rate, peak):
    return {"dtype": dtype, "formulation": "vmap", "M": M, "model_steps_per_s": rate, "speedup_vs_M1": rate / 100.0,
            "memory": {"peak_bytes_in_use": peak}}


def test_peaks_after_a_larger_one_are_bounds(tmp_path):
    # the order of session 10's run: fp32 M=1 (4 GiB), fp32 M=8 (31 GiB), then bf16 M=1 and M=8, whose
    # own peaks the running maximum (still 31 GiB) hides
    a = tmp_path / "results" / "a"
    a.mkdir(parents=True)
    (a / "g.json").write_text(json.dumps({"rows": [_row("float32", 1, 100.0, 4 * GiB), _row("float32", 8, 240.0, 31 * GiB),
                                                   _row("bfloat16", 1, 175.0, 31 * GiB), _row("bfloat16", 8, 268.0, 31 * GiB)]}))
    b = tmp_path / "results" / "b"
    b.mkdir()
    (b / "log.txt").write_text("noise\n" + json.dumps(_row("bfloat16", 1, 170.0, 2 * GiB)) + "\n"  # a log: one row a line
                               + json.dumps({"variant": "base", "steps_per_s": 200.0}) + "\n")  # not a grouped row
    rows = rows_from_files([a / "g.json", b / "log.txt"])
    assert [r["M"] for r in rows] == [1, 8, 1, 8, 1]
    assert peak_cells(rows) == ["4.0", "31.0", "≤ 31.0", "≤ 31.0", "2.0"]  # each file's own running maximum
    md = group_markdown(rows)
    assert "| bfloat16 | vmap | 1 | 175 | 1.75 | ≤ 31.0 | a |" in md and md.count("\n") == len(rows) + 1
    assert peak_cells([{"memory": {}}]) == ["–"]


def test_the_step_variants_probe_what_they_say(tmp_path, capsys):
    # the lone step's probes run on a tiny network, and mu_bf16's optimiser keeps its first moment in bf16
    import jax
    import jax.numpy as jnp

    from opgen_jax.bench.policy_bench import SMALL, bench_step_variants, progress
    from opgen_jax.policy import PolicyConfig
    from opgen_jax.policy.trainer import make_optimizer

    cfg = PolicyConfig(**SMALL)
    out = tmp_path / "variants.json"
    _, on_variant = progress(out)
    seen = []  # each variant is kept as soon as it is measured: the file on disk after each one

    def on_row(name, res):
        on_variant(name, res)
        seen.append((name, json.loads(out.read_text())))

    # not into the suite's persistent compilation cache: once (2026-12-21, the full suite on 2
    # workers) jaxlib 0.10's CPU executable.serialize() aborted the worker while writing this
    # test's step there, which it passes alone; the bench's own code does not touch the cache
    before = jax.config.jax_persistent_cache_min_compile_time_secs
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1e9)
    try:
        res = bench_step_variants(("mu_bf16", "no_ema"), "float32", batch_size=4, steps=2, cfg=cfg,
                                  repeats=1, num_points=16, on_row=on_row)
    finally:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", before)
    assert set(res["variants"]) == {"mu_bf16", "no_ema"}
    assert all(r > 0 for r in res["variants"].values())
    assert [name for name, _ in seen] == ["mu_bf16", "no_ema"]
    assert list(seen[0][1]["variants"]) == ["mu_bf16"] and seen[0][1]["partial"] is True
    assert seen[1][1]["variants"] == res["variants"]
    lines = [json.loads(x) for x in capsys.readouterr().out.splitlines() if x.startswith('{"variant"')]
    assert [(x["variant"], x["steps_per_s"]) for x in lines] == list(res["variants"].items())
    assert not list(tmp_path.glob(".*tmp-*"))
    params = {"w": jnp.ones((3, 2), jnp.float32)}
    mu = [leaf for leaf in jax.tree.leaves(make_optimizer(cfg, mu_dtype=jnp.bfloat16).init(params))
          if getattr(leaf, "shape", ()) == (3, 2)]
    assert sorted(str(leaf.dtype) for leaf in mu) == ["bfloat16", "float32"]  # mu in bf16, nu as the params
    mu0 = [leaf for leaf in jax.tree.leaves(make_optimizer(cfg).init(params)) if getattr(leaf, "shape", ()) == (3, 2)]
    assert [str(leaf.dtype) for leaf in mu0] == ["float32", "float32"]
