"""The late-action study's stored optima fly back to their verdicts."""

from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent


@pytest.mark.slow
@pytest.mark.parametrize("name", ["optima_sense0.json", "optima_sense100.json"])
def test_the_stored_late_action_study_flies_back(name):
    """The stored optima (python -m agents.fit_scheduled --optima-only): each file's count is
    its per-seed verdicts, every optimum holds the reel until the file's sensing time, and a feasible
    and an infeasible seed's optimum, flown again, get the stored verdict and score."""
    import json

    from agents.design.fit_scheduled import robust_score
    from agents.evaluation.ceiling import KNOT_TIMES, BatchFlyer

    d = json.loads((HERE / name).read_text())
    optima = d["optima"]
    assert [o["seed"] for o in optima] == list(range(d["seeds"])) and sum(o["feasible"] for o in optima) == d["feasible"]
    assert all(o["member"][0] == [max(d["sense_time_s"], 0.0), 0.0] for o in optima)
    flyer = BatchFlyer("control_benchmark_v1", "nominal", "lumped")
    vmax = flyer.cfg.command_range[1]
    picks = [next(o for o in optima if o["feasible"]), next(o for o in optima if not o["feasible"])]
    X = np.zeros((2, len(KNOT_TIMES)))
    for row, o in zip(X, picks, strict=True):
        t, v = np.asarray(o["member"]).T
        row[np.searchsorted(KNOT_TIMES, t)] = v / vmax
    for o, r in zip(picks, flyer.fly(X, [o["seed"] for o in picks]), strict=True):
        assert r["feasible"] == o["feasible"]
        assert robust_score(r) == pytest.approx(o["score"], rel=1e-6, abs=1e-9)
