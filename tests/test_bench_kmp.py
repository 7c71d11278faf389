"""The Fig. 6 benchmark runs and compares matched routes (its timings are not asserted)."""

import numpy as np

from sct_sim.benchmarks.kmp import format_table, run_benchmark, synthetic_approach_demos


def test_synthetic_demos_converge_on_the_grasp_point():
    demos = synthetic_approach_demos(n_demos=5, seed=1)
    assert len({len(d) for d in demos}) > 1  # different lengths: DTW is needed
    starts = np.array([d[0] for d in demos])
    ends = np.array([d[-1] for d in demos])
    assert starts.std(axis=0).max() > 10 * ends.std(axis=0).max()


def test_benchmark_rows_have_matched_effect():
    result = run_benchmark((20,), budget=0.0, min_repeats=1, progress=False)
    assert [r["P"] for r in result["rows"]] == [1, 2, 4, 10, 20]
    for r in result["rows"]:
        assert r["via_mismatch_m"] < 1e-4  # the via-points reproduce the null-space result
    assert "replace/null" in format_table(result)
