"""simulate's compiled recording (tether_env.physics.recording, the models' ``record`` and ``sample``
kernels) records exactly what the per-sample Python path records: every series, the final state
and every summary value, bit for bit, for the paper's scenarios and the benchmark, lumped and
dumbbell, passive and with reel policies (open loop, on a measurement, in tension mode).

The reference is simulate's own Python path (``_sample_python``: ``model.diagnostics`` and
``orbit_elements`` once per sample), forced by taking the model's kernels away, the way a model
without compiled kernels flies."""

import importlib
import math

import numpy as np
import pytest

from tether_env import policies
from tether_env.physics import dumbbell as db
from tether_env.physics import lumped as lm
from tether_env.physics import recording as rec
from tether_env.physics.registry import make_model
from tether_env.scenario import load_scenario

sim = importlib.import_module("tether_env.simulate")  # the module (the package exports the function)

ALTITUDE_SCHEDULE = """\
versus: probe_altitude_km
command: rate_m_s
points:
  - [100, -6]
  - [120, 8]
  - [200, 0]
"""

# name: (scenario, overrides, policy, record_states); "{alt}" is the schedule above (a policy that
# reads a measurement computed with BLAS dot products, so its commands follow the recorded bits)
CASES = {
    "thermal": ("paper_thermal", {}, None, False),
    "thermal_reel_states": ("paper_thermal", {}, "schedule:configs/policies/payout_then_reel_in.yaml", True),
    "table1_rigid": ("paper_table1", {}, None, False),
    "table1_dumbbell_states": ("paper_table1", {"model.kind": "dumbbell"}, None, True),
    "table1_lumped_altitude": ("paper_table1", {"model.kind": "lumped", "deployer.total_length_km": 30},
                               "{alt}", False),
    "calibrated_rigid": ("paper_calibrated", {}, None, False),
    "calibrated_lumped_rest_step": ("paper_calibrated", {"model.kind": "lumped", "integrator.dt_s": 0.03},
                                    None, False),
    "calibrated_dumbbell_tension": ("paper_calibrated", {"model.kind": "dumbbell", "thermal.enabled": True},
                                    "tension:2000", False),
    "impact_rigid": ("paper_calibrated", {"approach.eccentricity": 1.55}, None, False),
    "impact_lumped": ("paper_calibrated", {"approach.eccentricity": 1.55, "model.kind": "lumped"}, None, False),
    "time_limit_ctrl5": ("paper_thermal", {"run.max_time_s": 300, "run.ctrl_dt_s": 5}, "rate:3", False),
    "thermal_150_masses": ("paper_thermal", {"model.n_masses": 150, "run.max_time_s": 120}, None, False),
    "v1_passive": ("control_benchmark_v1", {}, None, False),
    "v1_schedule_states": ("control_benchmark_v1", {}, "schedule:configs/policies/open_loop_v1.yaml", True),
    "v1_tension_setpoint": ("control_benchmark_v1", {}, "tension-setpoint", False),  # agents' closed loop
    "v1_dumbbell_schedule": ("control_benchmark_v1", {"model.kind": "dumbbell"},
                             "schedule:configs/policies/open_loop_v1.yaml", False),
    "v1_dumbbell_altitude": ("control_benchmark_v1", {"model.kind": "dumbbell"}, "{alt}", False),
}


@pytest.fixture(scope="module")
def altitude_schedule(tmp_path_factory):
    path = tmp_path_factory.mktemp("schedules") / "altitude.yaml"
    path.write_text(ALTITUDE_SCHEDULE)
    return f"schedule:{path}"


def _policy(spec, altitude_schedule):
    return altitude_schedule if spec == "{alt}" else spec


def _run(monkeypatch, path, scenario, overrides, policy, states):
    """simulate on the compiled path or the Python path, and check that path was the one taken."""
    taken = []
    with monkeypatch.context() as m:
        for name in ("_sample_compiled", "_sample_python"):
            real = getattr(sim, name)

            def spy(*args, _real=real, _name=name, **kwargs):
                taken.append(_name)
                return _real(*args, **kwargs)

            m.setattr(sim, name, spy)
        if path == "python":
            m.setattr(lm.LumpedModel, "kernels", None)
            m.setattr(db.DumbbellModel, "kernels", None)
        res = sim.simulate(scenario, overrides, policy=policy, record_states=states)
    assert taken == [f"_sample_{path}"]
    return res


def assert_bit_identical(a: sim.SimulationResult, b: sim.SimulationResult) -> None:
    """Same series keys in the same order, every array with the same dtype, shape and bytes (NaN
    included), the same final state and the same summary (but the wall time)."""
    assert list(a.series) == list(b.series)
    for key in a.series:
        x, y = a.series[key], b.series[key]
        assert x.dtype == y.dtype and x.shape == y.shape, key
        if x.tobytes() != y.tobytes():
            rows = np.flatnonzero([u.tobytes() != v.tobytes() for u, v in zip(x, y, strict=True)])
            raise AssertionError(f"series {key!r} differs in {rows.size} samples, first at t = "
                                 f"{a.series['t_s'][rows[0]]} s: {x[rows[0]]!r} vs {y[rows[0]]!r}")
    assert a.final_state.tobytes() == b.final_state.tobytes()
    sa = {k: v for k, v in a.summary.items() if k != "wall_time_s"}
    sb = {k: v for k, v in b.summary.items() if k != "wall_time_s"}
    assert list(sa) == list(sb)
    assert sim.dumps_json(sa) == sim.dumps_json(sb)  # floats by repr (exact), NaN as null


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_recording_is_the_python_recording_bit_for_bit(case, monkeypatch, altitude_schedule):
    scenario, overrides, policy, states = CASES[case]
    if policy == "tension-setpoint" and policies._agent_registry() is None:
        pytest.skip("the agents (agents.evaluation.registry) are not importable")
    policy = _policy(policy, altitude_schedule)
    fast = _run(monkeypatch, "compiled", scenario, overrides, policy, states)
    slow = _run(monkeypatch, "python", scenario, overrides, policy, states)
    assert len(fast.series["t_s"]) > 100
    assert_bit_identical(fast, slow)


def test_the_cases_exercise_what_they_claim(monkeypatch, altitude_schedule):
    """The reeling cases split and merge beads, the impact and time-limit cases end that way, the
    feedback policy's commands vary (so a changed measurement bit would change the trajectory)."""
    def run(case):
        scenario, overrides, policy, states = CASES[case]
        return _run(monkeypatch, "compiled", scenario, overrides, _policy(policy, altitude_schedule), states)

    reel = run("thermal_reel_states")
    assert np.unique(reel.series["n_beads"]).size > 1
    assert reel.series["state"].shape == (len(reel.series["t_s"]), reel.model.layout.n_state)
    assert run("impact_lumped").summary["outcome"] == "impact"
    assert run("time_limit_ctrl5").summary["outcome"] == "max_time"
    alt = run("table1_lumped_altitude")
    assert np.unique(alt.series["command"]).size > 10
    assert np.unique(alt.series["n_beads"]).size > 1


def test_the_comparison_sees_one_ulp(monkeypatch):
    """The bit-identity check is not vacuous: one ulp in one sample of one series fails it."""
    a = _run(monkeypatch, "compiled", "paper_calibrated", {"run.max_time_s": 20}, None, False)
    b = _run(monkeypatch, "compiled", "paper_calibrated", {"run.max_time_s": 20}, None, False)
    assert_bit_identical(a, b)
    b.series["alpha_rad"][7] = np.nextafter(b.series["alpha_rad"][7], np.inf)
    with pytest.raises(AssertionError):
        assert_bit_identical(a, b)


def test_full_row_buffers_are_copied_out_in_order(monkeypatch):
    """A pass longer than the row buffer (here 16 rows) records the same as one buffer."""
    args = ("paper_thermal", {}, "schedule:configs/policies/payout_then_reel_in.yaml", True)
    whole = _run(monkeypatch, "compiled", *args)
    monkeypatch.setattr(sim, "SAMPLE_BUFFER_BYTES", 1.0)
    pieces = _run(monkeypatch, "compiled", *args)
    assert_bit_identical(whole, pieces)


def test_dop853_and_kernel_free_models_take_the_python_path(monkeypatch):
    taken = []
    real = sim._sample_python
    monkeypatch.setattr(sim, "_sample_python", lambda *a, **k: taken.append(1) or real(*a, **k))
    res = sim.simulate("paper_table1", {"integrator.method": "dop853", "run.max_time_s": 20})
    assert taken == [1] and len(res.series["t_s"]) == 21


def test_progress_bar_counts_the_simulated_time(monkeypatch):
    pytest.importorskip("tqdm")
    import tqdm

    seen = []
    real = tqdm.tqdm

    class Bar(real):
        def close(self):
            seen.append(self.n)
            super().close()

    monkeypatch.setattr(tqdm, "tqdm", Bar)
    res = sim.simulate("paper_calibrated", {"run.max_time_s": 30}, progress=True)
    assert res.summary["outcome"] == "max_time"
    assert seen and all(n == pytest.approx(30.0) for n in seen)  # (tqdm closes again on deletion)


@pytest.mark.parametrize("kind, overrides", [
    ("lumped", {"deployer.total_length_km": 30}),  # n_max > n: padded profiles
    ("lumped", {"model.n_masses": 3}),  # the fewest beads
    ("lumped", {"model.n_masses": 150}),  # sums of more than 128 terms (numpy's pairwise halving)
    ("dumbbell", {}), ("rigid", {}),
])
def test_record_layout_is_the_diagnostics(kind, overrides):
    """The compiled row's columns are the diagnostics dict's keys, in order, with their shapes, and
    its values are the Python ones at the start."""
    scn = load_scenario("paper_thermal", {"model.kind": kind, **overrides})
    model = make_model(scn)
    y = model.initial_state()
    diag = model.diagnostics(0.0, y)
    layout = model.record_layout()
    assert [k for k, _ in layout] == list(diag)
    assert [shape for _, shape in layout] == [np.shape(v) for v in diag.values()]
    width = rec.C_DIAG + sum(math.prod(s) for _, s in layout) + 1
    row = np.full(width, -1.0)
    model.kernels.record(row, 0.0, y, model.cmd, model.lane_args())
    flat = np.concatenate([np.ravel(np.asarray(v, dtype=float)) for v in diag.values()])
    assert row[rec.C_DIAG:-1].tobytes() == flat.tobytes()
    assert row[-1] == -1.0  # the command column is the caller's


def test_pairwise_sum_is_numpys():
    rng = np.random.default_rng(3)
    for n in [*range(1, 140), 255, 256, 257, 1000, 4099]:
        a = rng.standard_normal(n + 5) * 10.0 ** rng.uniform(-3, 8)
        lo = int(rng.integers(0, 5))
        assert rec.pairwise_sum(a, lo, n) == a[lo:lo + n].sum()
        assert rec.pairwise_sum(a, lo, n) / n == a[lo:lo + n].mean()


def test_nan_max_is_numpys():
    rng = np.random.default_rng(4)
    for n in range(1, 40):
        a = rng.standard_normal(n)
        assert rec.nan_max(a, 0, n) == a.max()
        a[rng.integers(0, n)] = np.nan
        assert np.isnan(rec.nan_max(a, 0, n))


def test_c_pow_is_pythons_power():
    """Python's l**2 is C pow, which glibc does not always round like l * l; c_pow is the same call."""
    x = np.random.default_rng(5).uniform(1e3, 5e4, 20000)
    squares = np.array([v ** 2 for v in x.tolist()])
    assert all(rec.c_pow(v, 2.0) == s for v, s in zip(x.tolist(), squares.tolist(), strict=True))
