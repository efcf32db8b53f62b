"""Fuzz test of the CLI and the scenario layer: hypothesis over ``--set``
values, whole YAML scenario documents and schedule files. Whatever the input, ``simulate --json``
either exits 0 with valid JSON (no NaN) or exits 2 with a message that names the key or the file;
it never raises (a traceback would fail the test).

The default run is a bounded, deterministic profile (``derandomize=True``, 50 examples per test,
no example database); the ``*_long`` variants (1000 examples each, ~40 s) are marked ``slow``: the
README's test command runs them too, ``-m "not slow"`` leaves them out. Valid inputs that would only be slow (a tiny
step or sampling, a large chain) are skipped with ``assume``: speed is not what this tests.
"""

import dataclasses
import math

import pytest
import yaml
from cli_helpers import run_cli, strict_json
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from tether_env import scenario as scenario_mod
from tether_env.scenario import SCENARIO_DIR, load_scenario
from tether_env.simulate import make_model

COMMON = dict(deadline=None, database=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                     HealthCheck.too_slow])
BOUNDED = settings(max_examples=50, derandomize=True, **COMMON)
LONG = settings(max_examples=1000, **COMMON)

#: every scenario key as section.key (the planet's name too)
KEYS = ["planet.name"] + [f"{sec}.{f.metadata['key']}" for sec, cls in scenario_mod._SECTIONS.items()
                          for f in dataclasses.fields(cls)]
#: the fast, short base every example starts from (the fuzzed values come after, so they may change it)
BASE = {"model.kind": "rigid", "model.n_elements": 5, "run.max_time_s": 20.0, "run.output_dt_s": 2.0}
CHOICES = ["rigid", "dumbbell", "lumped", "equilibrium", "unstretched", "exponential", "table", "rk4", "dop853",
           "stretched", "unstrained", "mars", "earth", "venus"]

hostile = st.one_of(
    st.integers(), st.just(10**400), st.just(-(10**400)),
    st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=-1e4, max_value=1e4),
    st.text(max_size=12), st.booleans(), st.none(), st.sampled_from(CHOICES),
    st.lists(st.integers(min_value=-5, max_value=5), max_size=3),
    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2),
)


def _as_text(value) -> str:
    """A --set value as a user would type it (YAML flow syntax)."""
    if isinstance(value, str):
        return value
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


set_items = st.lists(st.tuples(st.one_of(st.sampled_from(KEYS), st.sampled_from(["model.colour", "wing.span_m",
                                                                                 "nodot", "a.b.c"])),
                               st.one_of(hostile.map(_as_text), st.text(max_size=12))),
                     min_size=1, max_size=3)


def _slow_but_valid(path, sets: dict) -> bool:
    """A valid scenario that would only take long (what this test is not about)."""
    try:
        scn = load_scenario(path, sets)
        dt = scn.integrator.dt_s or make_model(scn).default_dt()
    except Exception:  # noqa: BLE001 - invalid: the CLI must say so, the test checks that
        return False
    t = scn.run.max_time_s
    return (t / dt > 2e4 or t / scn.run.output_dt_s > 2e3 or (scn.model.kind == "lumped" and scn.model.n_masses > 40)
            or scn.model.n_elements > 100 or (scn.integrator.method == "dop853" and scn.model.kind == "lumped")
            or (scn.integrator.method == "dop853" and scn.integrator.rtol < 1e-9))






def _check(rc, out, err, names):
    """Exit 0 with a valid JSON summary, or exit 2 with a message naming a key or a file."""
    assert rc in (0, 2), (rc, err)
    if rc == 0:
        summary = strict_json(out)
        assert summary["outcome"] in ("captured", "escaped", "impact", "numerical_failure", "max_time")
        if summary["outcome"] in ("impact", "numerical_failure"):
            assert summary["within_limits"] is False
    else:
        assert "error:" in err and "Traceback" not in err
        assert any(n in err for n in names) or "section '" in err or "--set" in err or "--policy" in err, err


def _check_sets(capsys, items):
    sets = {**BASE, **{k: scenario_mod._parse_value(v) for k, v in items if "=" not in k and k.count(".") == 1}}
    assume(not _slow_but_valid("paper_calibrated", sets))
    argv = ["simulate", "paper_calibrated", "--json"]
    for k, v in BASE.items():
        argv += ["--set", f"{k}={v}"]
    for k, v in items:
        argv += ["--set", f"{k}={v}"]
    rc, out, err = run_cli(capsys, argv)
    _check(rc, out, err, KEYS + [k for k, _ in items] + [str(SCENARIO_DIR)])


@BOUNDED
@given(items=set_items)
def test_fuzz_set_values(capsys, items):
    _check_sets(capsys, items)


@pytest.mark.slow
@LONG
@given(items=set_items)
def test_fuzz_set_values_long(capsys, items):
    _check_sets(capsys, items)


# --- whole YAML documents ------------------------------------------------------------------------
def _base_doc() -> dict:
    raw = scenario_mod._read_raw(SCENARIO_DIR / "paper_calibrated.yaml")
    for k, v in BASE.items():
        sec, key = k.split(".")
        raw[sec][key] = v
    return raw


SECTIONS = list(scenario_mod._SECTIONS) + ["planet"]
mutation = st.one_of(
    st.tuples(st.just("set"), st.sampled_from(KEYS), hostile),
    st.tuples(st.just("delete_key"), st.sampled_from(KEYS), st.none()),
    st.tuples(st.just("delete_section"), st.sampled_from(SECTIONS), st.none()),
    st.tuples(st.just("section"), st.sampled_from(SECTIONS + ["extra"]), hostile),
    st.tuples(st.just("unknown_key"), st.sampled_from(SECTIONS), hostile),
    st.tuples(st.just("base"), st.just("base"), hostile),
)
documents = st.tuples(st.lists(mutation, max_size=3),
                      st.sampled_from(["yaml", "yaml", "yaml", "duplicate", "binary", "truncated", "not_mapping"]))


def _render(doc: dict, form: str, mutations) -> bytes:
    for op, where, value in mutations:
        sec, _, key = where.partition(".")
        if op == "set" and isinstance(doc.get(sec), dict):
            doc[sec][key] = value
        elif op == "delete_key" and isinstance(doc.get(sec), dict):
            doc[sec].pop(key, None)
        elif op == "delete_section":
            doc.pop(where, None)
        elif op == "section":
            doc[where] = value
        elif op == "unknown_key" and isinstance(doc.get(where), dict):
            doc[where]["zz_unknown"] = value
        elif op == "base":
            doc["base"] = value
    text = yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)
    if form == "duplicate":
        text += "run:\n  max_time_s: 10.0\n"
    elif form == "truncated":
        text = text[: len(text) // 2] + "\n  [unclosed: {\n"
    elif form == "not_mapping":
        text = "- " + text.replace("\n", "\n  ")
    data = text.encode("utf-8")
    if form == "binary":
        data = bytes(range(128, 256)) + data
    return data


def _check_document(capsys, tmp_path_factory, mutations, form):
    path = tmp_path_factory.mktemp("doc") / "scenario.yaml"
    path.write_bytes(_render(_base_doc(), form, mutations))
    assume(not _slow_but_valid(path, {}))
    rc, out, err = run_cli(capsys, ["simulate", str(path), "--json"])
    _check(rc, out, err, KEYS + [str(path)])


@BOUNDED
@given(doc=documents)
def test_fuzz_yaml_documents(capsys, tmp_path_factory, doc):
    _check_document(capsys, tmp_path_factory, *doc)


@pytest.mark.slow
@LONG
@given(doc=documents)
def test_fuzz_yaml_documents_long(capsys, tmp_path_factory, doc):
    _check_document(capsys, tmp_path_factory, *doc)


# --- schedule files ------------------------------------------------------------------------------
numbers = st.one_of(st.floats(min_value=-300.0, max_value=300.0), st.integers(min_value=-300, max_value=300))
points = st.one_of(
    st.lists(st.tuples(numbers, numbers).map(list), min_size=1, max_size=4),  # often valid (x may not increase)
    st.lists(st.lists(st.one_of(numbers, hostile), max_size=3), max_size=3),  # ragged, odd entries
    hostile,
)
schedules = st.fixed_dictionaries(
    {"versus": st.one_of(st.sampled_from(["time_s", "cm_altitude_km", "eccentricity"]), hostile),
     "command": st.one_of(st.sampled_from(["rate_m_s", "length_km", "tension_N"]), hostile),
     "points": points},
    optional={"length_time_constant_s": st.one_of(st.floats(min_value=0.1, max_value=100.0), hostile),
              "zz_unknown": hostile})


def _check_schedule(capsys, tmp_path_factory, sched):
    path = tmp_path_factory.mktemp("sched") / "schedule.yaml"
    path.write_text(yaml.safe_dump(sched, allow_unicode=True))
    argv = ["simulate", "paper_calibrated", "--json", "--policy", f"schedule:{path}"]
    for k, v in BASE.items():
        argv += ["--set", f"{k}={v}"]
    rc, out, err = run_cli(capsys, argv)
    _check(rc, out, err, [str(path)])
    if rc == 0:
        assert math.isfinite(strict_json(out)["sim_time_s"])


@BOUNDED
@given(sched=schedules)
def test_fuzz_schedule_files(capsys, tmp_path_factory, sched):
    _check_schedule(capsys, tmp_path_factory, sched)


@pytest.mark.slow
@LONG
@given(sched=schedules)
def test_fuzz_schedule_files_long(capsys, tmp_path_factory, sched):
    _check_schedule(capsys, tmp_path_factory, sched)
