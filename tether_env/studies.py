"""Design studies on top of :func:`tether_env.simulate`: parameter sweeps, Monte Carlo samples and
the capture corridor.

* :func:`sweep` runs a grid (cartesian product of ``KEY=START:STOP:N`` axes, file units) or Monte
  Carlo samples (a named dispersion set, :mod:`tether_env.dispersions`) of any scenario, on a local
  process pool (default), serially, or on a Dask cluster (``executor="dask"`` with the scheduler's
  ``address``, or a local cluster without one; Dask is the optional ``cluster`` extra, imported
  only then). Every run is independent and deterministic, so the pool gives
  the same numbers as the serial run.
* :func:`corridor` finds, by a bracketing scan and bisection, the interval of one entry parameter
  over which a policy captures into a bound orbit within the tension and temperature limits (the
  capture corridor, as AMAT reports it for untethered aerocapture), and its width.
"""

from __future__ import annotations

import contextlib
import csv
import io
import itertools
import json
import math
import os
import signal
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tether_env import dispersions as disp
from tether_env.scenario import Scenario, ScenarioError, check_key, load_scenario, parse_set, to_dict

#: summary fields written to the sweep table, besides the swept parameters
SUMMARY_FIELDS = ("outcome", "captured", "bound_orbit", "within_limits", "captured_within_limits", "e_min",
                  "e_final", "periapsis_km", "apoapsis_km", "max_tension_N", "strength_N", "max_temperature_K",
                  "min_probe_altitude_km", "tether_length_final_km", "deployer_work_J", "sim_time_s",
                  "wall_time_s")

#: the most bisection steps per corridor edge (the bracket shrinks by 2^-60 of the scan step)
MAX_BISECTIONS = 60

#: corridor success criteria: name -> summary key that must be true
CRITERIA = {"capture": "captured", "bound": "bound_orbit", "within-limits": "captured_within_limits"}


def parse_axis(text: str) -> tuple[str, np.ndarray]:
    """``KEY=START:STOP:N`` -> (key, N values from START to STOP inclusive)."""
    if "=" not in text:
        raise ValueError(f"--param {text!r}: expected KEY=START:STOP:N, e.g. approach.initial_radius_km=3650:3660:11")
    key, _, rng = text.partition("=")
    parts = rng.split(":")
    if len(parts) != 3:
        raise ValueError(f"--param {text!r}: expected KEY=START:STOP:N")
    try:
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--param {text!r}: START and STOP must be numbers and N an integer") from None
    if n < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"--param {text!r}: N must be >= 1 and START, STOP finite")
    return key.strip(), np.linspace(start, stop, n)


class SweepInterrupted(Exception):
    """A sweep stopped by SIGINT or SIGTERM: the finished rows are in the CSV (``--resume`` goes on)."""

    def __init__(self, signum: int, done: int, total: int, path: Path | None):
        self.signum, self.done, self.total, self.path = signum, done, total, path
        name = signal.Signals(signum).name
        where = f"; they are in {path}, rerun with --resume to finish" if path else ""
        super().__init__(f"sweep interrupted by {name}: {done} of {total} runs finished{where}")


class _Stop(BaseException):
    """Raised in the main process by the SIGTERM handler (a BaseException, like KeyboardInterrupt,
    so that no ``except Exception`` on the way swallows it)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _run_one(args) -> dict:
    """One simulation for a pool worker: (scenario, overrides, policy, extra columns) -> summary row.
    A point that cannot run is a row too: outcome ``invalid`` (a validation error: a ValueError) or
    ``error`` (anything else), with the message in ``error``."""
    from tether_env.simulate import simulate

    scn, overrides, policy, meta = args
    error = None
    try:
        summ = simulate(scn, overrides, policy=policy).summary
    except (ValueError, ScenarioError) as exc:  # an invalid point of the grid: a row, not a crash
        summ, error = {"outcome": "invalid"}, str(exc)
    except Exception as exc:  # noqa: BLE001 - any failure of one point is recorded, the others go on
        summ, error = {"outcome": "error"}, f"{type(exc).__name__}: {exc}"
    row = {**meta, **overrides}
    row.update({k: summ.get(k) for k in SUMMARY_FIELDS})
    row["error"] = error
    return row


def _ignore_sigint() -> None:
    """Pool workers: Ctrl-C is the parent's to handle (it terminates them); SIGTERM ends them (the
    parent's handler, inherited through fork, would not)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _map(fn, jobs: list, executor: str, workers: int | None, progress: bool, address: str | None = None,
         on_row=None) -> list:
    """``fn`` over ``jobs`` (results in job order); ``on_row(i, row)`` as each one finishes (in
    completion order). A SIGINT or SIGTERM stops the pool's workers and raises :class:`_Stop`
    (KeyboardInterrupt for SIGINT)."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="sweep")
    out: list = [None] * len(jobs)

    def done(i, r):
        out[i] = r
        if on_row is not None:
            on_row(i, r)
        if bar is not None:
            bar.update()

    try:
        cores = workers or os.cpu_count() or 1  # None: all cores, as --workers says
        if executor == "serial" or (executor == "process" and (cores == 1 or len(jobs) <= 1)):
            for i, j in enumerate(jobs):
                done(i, fn(j))
        elif executor == "process":
            import multiprocessing as mp

            # multiprocessing's Pool (not concurrent.futures): its terminate() stops the workers at
            # once when the sweep is interrupted; the with-block calls it on any exit
            with mp.Pool(processes=workers, initializer=_ignore_sigint) as pool:
                for i, r in pool.imap_unordered(_call_indexed, [(fn, i, j) for i, j in enumerate(jobs)]):
                    done(i, r)
        elif executor == "dask":
            try:
                from distributed import Client, as_completed
            except ImportError:
                raise ValueError("--executor dask: Dask is not installed; pip install 'tether-aerocapture[cluster]' "
                                 "(dask[distributed])") from None
            # an existing cluster's scheduler address (e.g. tcp://head:8786), or a local cluster
            quiet = contextlib.ExitStack()
            try:
                with (Client(address) if address else _local_dask_client(workers or 2)) as client:
                    futures = client.map(_call_indexed, [(fn, i, j) for i, j in enumerate(jobs)], pure=False)
                    try:
                        for fut in as_completed(futures):
                            done(*fut.result())
                    except BaseException:
                        # stopping: the rows are kept; Dask's own warnings as it cancels the tasks and
                        # stops the workers ("ended with CancelledError", "still alive ... killing")
                        # are not the user's news
                        quiet.enter_context(_quiet_loggers("distributed"))
                        client.cancel(futures)
                        raise
            finally:
                quiet.close()
        else:
            raise ValueError(f"--executor {executor!r}: expected process, serial or dask")
    finally:
        if bar is not None:
            bar.close()
    return out


def _local_dask_client(workers: int):
    """A Dask client of a local cluster of ``workers`` single-threaded worker processes that ignore
    SIGINT: Ctrl-C reaches the whole foreground process group, and it is the sweep's to handle
    (it cancels the tasks and stops the cluster) rather than each worker's, which would print a
    KeyboardInterrupt traceback. An ignored signal stays ignored in a spawned process."""
    import logging
    import threading

    from distributed import Client

    main = threading.current_thread() is threading.main_thread()
    prev = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        # silence_logs: the workers' warnings at ERROR (a cancelled task "ended with CancelledError"
        # at every interrupted sweep); a failing point is a row with its error anyway
        return Client(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR)
    finally:
        if main:
            signal.signal(signal.SIGINT, prev)


@contextlib.contextmanager
def _quiet_loggers(name: str):
    """Logger ``name`` and its children at CRITICAL for the block (their levels restored after)."""
    import logging

    loggers = [logging.getLogger(name)] + [lg for key, lg in logging.root.manager.loggerDict.items()
                                           if key.startswith(name + ".") and isinstance(lg, logging.Logger)]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


def _call_indexed(task: tuple) -> tuple[int, dict]:
    fn, i, job = task
    return i, fn(job)


def _cell(v) -> str:
    """A value as csv.DictWriter writes it (the identity of a row on --resume)."""
    return "" if v is None else str(v)


def _parse_cell(text: str):
    """A CSV cell back to a value: "" -> None, True/False, numbers, else the text."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text


def sweep(scenario: Scenario | str, axes: list[str] | None = None, *, dispersions: str | None = None,
          samples: int = 0, seed: int = 0, policy: str | None = None, executor: str = "process",
          workers: int | None = None, progress: bool = False, overrides=None,
          address: str | None = None, csv_path: str | Path | None = None, resume: bool = False,
          overwrite: bool = False) -> list[dict]:
    """Run a grid over ``axes`` (``KEY=START:STOP:N`` strings) and/or ``samples`` Monte Carlo draws of
    ``dispersions``; returns one row per run (the overrides, then :data:`SUMMARY_FIELDS`, then
    ``error``: the message of a point that could not run, else None). Every value of every axis is
    checked against the scenario before the first run (ScenarioError naming ``--param``).

    ``csv_path``: write each row to this CSV as it finishes (appended and flushed, so an interrupted
    or failing sweep keeps every finished run); the file is opened before the first run (an
    unwritable path fails at once) and rewritten in grid order when the sweep completes. The
    sweep's defining arguments are recorded beside it (:func:`record_path`: ``sweep.json`` for
    ``sweep.csv``). An existing CSV is refused unless ``resume`` or ``overwrite``.
    ``resume``: keep the rows already in ``csv_path`` and run only the missing ones; refused when
    the recorded arguments differ from these (the message names what differs). A torn last row
    (the process killed while writing it) is dropped and its point run again.
    SIGINT / SIGTERM stop the workers and raise :class:`SweepInterrupted`.
    """
    scn = load_scenario(scenario, overrides)
    grid_axes = [parse_axis(a) for a in (axes or [])]
    keys = [k for k, _ in grid_axes]
    for k in keys:
        if keys.count(k) > 1:
            raise ValueError(f"--param {k}: given {keys.count(k)} times; each key may be swept once")
    if samples and not dispersions:
        raise ValueError(f"--samples {samples}: Monte Carlo samples need a dispersion set (--dispersions "
                         f"{'|'.join(disp.names())})")
    if dispersions and not samples:
        raise ValueError(f"--dispersions {dispersions}: needs --samples N (>= 1), the number of draws")
    if resume and csv_path is None:
        raise ValueError("--resume needs the CSV of the earlier run (--out)")
    if resume and overwrite:
        raise ValueError("--resume and --overwrite: choose one (go on with the earlier rows, or replace them)")
    for text, (key, values) in zip(axes or [], grid_axes, strict=True):  # every value, before any run
        check_axis(scn, text, key, values)
    points = [dict(zip(keys, map(float, combo), strict=True))
              for combo in itertools.product(*[v for _, v in grid_axes])] or [{}]
    jobs = []
    if dispersions and samples > 0:
        rng = np.random.default_rng(seed)
        for point in points:
            base = scn.replace(**point) if point else scn
            disp.check(dispersions, base)  # before any run: a draw the scenario does not allow
            for i in range(samples):
                draw = disp.draw(dispersions, rng, base)
                jobs.append((scn, {**draw, **point}, policy, {"sample": i}))
    else:
        jobs = [(scn, point, policy, {}) for point in points]
    _check_memory(scn, points, executor, workers, address, len(jobs))
    id_cols: list[str] = []
    for _, ov, _, meta in jobs:
        for k in (*meta, *ov):
            if k not in id_cols:
                id_cols.append(k)
    columns = [*id_cols, *SUMMARY_FIELDS, "error"]

    def identity(row: dict) -> tuple:
        return tuple(_cell(row.get(k)) for k in id_cols)

    rows: list = [None] * len(jobs)
    todo = list(range(len(jobs)))
    f = writer = None
    if csv_path is not None:
        csv_path = Path(csv_path)
        record = sweep_record(scenario, scn, axes, dispersions, samples, seed, policy, overrides)
        old = {}
        if csv_path.exists() and not csv_path.is_file():
            raise ValueError(f"--out: {csv_path} exists and is not a file")
        if csv_path.is_file() and not resume and not overwrite:
            raise ValueError(f"--out: {csv_path} exists (an earlier sweep's rows); pass --resume to go on with "
                             "it, --overwrite to replace it, or choose another --out")
        if resume and csv_path.is_file():
            old = _read_rows(csv_path, columns, id_cols, record)
            todo = []
            for i, (_, ov, _, meta) in enumerate(jobs):
                got = old.get(identity({**meta, **ov}))
                if got is None:
                    todo.append(i)
                else:
                    rows[i] = got
        try:
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            _write_record(record_path(csv_path), record)
            f = csv_path.open("a" if old else "w", newline="")
        except OSError as exc:
            raise ValueError(f"--out: cannot write {csv_path} ({exc.strerror or exc})") from None
        writer = csv.DictWriter(f, fieldnames=columns)
        if not old:
            writer.writeheader()
            f.flush()

    def on_row(j: int, row: dict) -> None:
        rows[todo[j]] = row
        if writer is not None:
            writer.writerow(row)
            f.flush()

    def on_term(signum, frame):
        raise _Stop(signum)

    import threading

    main = threading.current_thread() is threading.main_thread()
    prev = signal.signal(signal.SIGTERM, on_term) if main else None
    try:
        _map(_run_one, [jobs[i] for i in todo], executor, workers, progress, address, on_row=on_row)
    except (KeyboardInterrupt, _Stop) as exc:
        signum = exc.signum if isinstance(exc, _Stop) else signal.SIGINT
        raise SweepInterrupted(signum, sum(r is not None for r in rows), len(jobs), csv_path) from None
    finally:
        if main:
            signal.signal(signal.SIGTERM, prev)
        if f is not None:
            f.close()
    if csv_path is not None:  # complete: the same file in grid order (written aside, then renamed)
        tmp = csv_path.with_name(csv_path.name + ".tmp")
        _write_rows(rows, columns, tmp)
        os.replace(tmp, csv_path)
    return rows


def _check_memory(scn: Scenario, points: list[dict], executor: str, workers: int | None, address: str | None,
                  n_jobs: int) -> None:
    """Before the first run: every point's recording, times the runs that go at once on this
    machine, must fit in its memory (:func:`tether_env.simulate.check_recording`; not checked for a
    remote Dask cluster, whose memory is elsewhere)."""
    from tether_env.physics.registry import make_model
    from tether_env.simulate import check_recording, model_record_values

    if executor == "dask" and address:
        return
    if executor == "serial" or (executor == "process" and (workers or 1) == 1):
        parallel = 1
    else:
        parallel = workers or (2 if executor == "dask" else os.cpu_count() or 1)
    parallel = max(1, min(parallel, n_jobs))
    for point in points:
        at = scn.replace(**point) if point else scn
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the size warning is each run's to give
            try:
                model = make_model(at)
            except (ValueError, ScenarioError):
                continue  # a point that cannot be built is a row with its error
            check_recording(at, model_record_values(model), parallel=parallel)


def check_axis(scn: Scenario, text: str, key: str, values) -> None:
    """ScenarioError naming ``--param`` unless ``key`` is a scenario key and every one of ``values``
    is allowed there (each with the other keys at the scenario's values)."""
    check_key(key, text.partition("=")[2], flag="--param", source=scn.source)
    for v in values:
        try:
            scn.replace(**{key: float(v)})
        except ScenarioError as exc:
            raise ScenarioError(f"--param {text}: the value {float(v):g} is not allowed ({exc})") from None


#: the arguments that define a sweep (what sweep.json records), and the option that gives each
RECORD_FLAGS = (("set", "--set"), ("param", "--param"), ("dispersions", "--dispersions"),
                ("samples", "--samples"), ("seed", "--seed"), ("policy", "--policy"))


def record_path(csv_path: str | Path) -> Path:
    """The record of the sweep whose rows are ``csv_path``: ``sweep.json`` beside ``sweep.csv``."""
    return Path(csv_path).with_suffix(".json")


def _jsonable(value):
    return json.loads(json.dumps(value, default=str))


def sweep_record(scenario, scn: Scenario, axes, dispersions, samples, seed, policy, overrides) -> dict:
    """What defines a sweep: its arguments (the scenario as given, ``--set``, ``--param``, the
    dispersion set, samples and seed, the policy) and the scenario they resolve to (file units).
    ``--resume`` goes on only with the same."""
    sets = parse_set(overrides) if isinstance(overrides, list) else dict(overrides or {})
    if policy is None or isinstance(policy, str):
        pol = policy or "passive"
    else:
        pol = f"{type(policy).__module__}.{type(policy).__qualname__}:{getattr(policy, 'name', '')}"
    monte_carlo = bool(dispersions and samples)
    return _jsonable({
        "format": 1,
        "arguments": {"scenario": scenario if isinstance(scenario, (str, Path)) else scn.name,
                      "set": sets, "param": list(axes or []), "dispersions": dispersions or None,
                      "samples": int(samples) if monte_carlo else 0, "seed": int(seed) if monte_carlo else None,
                      "policy": pol},
        "scenario_file": scn.source,
        "scenario": to_dict(scn)})


def _write_record(path: Path, record: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(record, indent=2) + "\n")
    os.replace(tmp, path)


def _record_differences(old: dict, new: dict) -> list[str]:
    """What differs between two :func:`sweep_record` records, in words (empty if nothing)."""
    out = []
    a, b = old.get("arguments", {}), new["arguments"]
    for key, flag in RECORD_FLAGS:
        if a.get(key) != b[key]:
            out.append(f"{flag} was {a.get(key)!r}, now {b[key]!r}")
    if not out and old.get("scenario") != new["scenario"]:
        keys = []
        so, sn = old.get("scenario") or {}, new["scenario"]
        for section in sorted(set(so) | set(sn)):
            x, y = so.get(section), sn.get(section)
            if isinstance(x, dict) and isinstance(y, dict):
                keys += [f"{section}.{k} was {x.get(k)!r}, now {y.get(k)!r}"
                         for k in sorted(set(x) | set(y)) if x.get(k) != y.get(k)]
            elif x != y:
                keys.append(f"{section} was {x!r}, now {y!r}")
        shown = "; ".join(keys[:3]) + ("; ..." if len(keys) > 3 else "")
        out.append(f"the scenario {b['scenario']!r} ({new['scenario_file']}) is not the one the sweep ran: {shown}")
    return out


def _read_rows(csv_path: Path, columns: list[str], id_cols: list[str], record: dict) -> dict:
    """The rows of an earlier sweep's CSV by identity, checked against this sweep (its columns and
    its record, :func:`record_path`); a torn last row (no line end, or fields missing) is dropped
    and the file rewritten without it, so that its point runs again."""
    rec_path = record_path(csv_path)
    if rec_path.is_file():
        try:
            old_record = json.loads(rec_path.read_text())
        except (OSError, ValueError) as exc:
            raise ValueError(f"--resume: {rec_path} (the sweep's record) cannot be read ({exc}); start again "
                             "without --resume (--overwrite)") from None
        diffs = _record_differences(old_record if isinstance(old_record, dict) else {}, record)
    else:
        diffs = None
        warnings.warn(f"--resume: {csv_path} has no record of its arguments beside it ({rec_path.name}); only "
                      "its columns are checked", stacklevel=3)
    with csv_path.open(newline="") as fh:
        text = fh.read()
    if not text.strip():
        return {}
    reader = csv.DictReader(io.StringIO(text), restkey="\0extra")
    if reader.fieldnames != columns:
        also = f" ({'; '.join(diffs)})" if diffs else ""
        raise ValueError(f"--resume: {csv_path} has columns {reader.fieldnames}, this sweep writes "
                         f"{columns}{also}; resume with the same --param/--dispersions/--samples, or "
                         f"start again with --overwrite")
    if diffs:
        raise ValueError(f"--resume: {csv_path} holds another sweep's rows: {'; '.join(diffs)} "
                         f"(recorded in {rec_path.name}); resume with the same arguments, or start again "
                         "with --overwrite")
    records = []
    try:
        for r in reader:
            records.append(r)
    except csv.Error:  # a quoted field torn open at the end
        pass
    torn = not text.endswith("\n")
    good = [r for r in records if None not in r.values() and "\0extra" not in r]
    if torn and good and records and good[-1] is records[-1]:
        good.pop()  # the last row has its fields but not its line end: its last field may be cut
    old = {tuple(r[k] for k in id_cols): {k: _parse_cell(r[k]) for k in columns} for r in good}
    if len(good) != len(records) or torn:
        tmp = csv_path.with_name(csv_path.name + ".tmp")
        with tmp.open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns)
            w.writeheader()
            w.writerows(good)
        os.replace(tmp, csv_path)
    return old


def _write_rows(rows: list[dict], keys: list[str], path: Path) -> None:
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def write_table(rows: list[dict], path: str | Path) -> Path:
    """Write sweep rows as CSV (one column per override and summary field)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    _write_rows(rows, keys, path)
    return path


def plot_sweep(rows: list[dict], axes: list[str], out_dir: str | Path) -> list[Path]:
    """Plots of a sweep: e_final and max tension against a 1-D axis, or a 2-D map of e_final."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = [parse_axis(a)[0] for a in axes]
    files = []
    ok = [r for r in rows if r.get("e_final") is not None]
    if len(keys) == 1 and ok:
        k = keys[0]
        x = np.array([r[k] for r in ok])
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        ax[0].plot(x, [r["e_final"] for r in ok], "o-")
        ax[0].axhline(1.0, color="k", lw=0.6, ls="--")
        ax[0].set(xlabel=k, ylabel="final eccentricity")
        ax[1].plot(x, [r["max_tension_N"] for r in ok], "o-", label="max tension")
        ax[1].axhline(ok[0]["strength_N"], color="r", ls="--", lw=0.8, label="strength")
        ax[1].set(xlabel=k, ylabel="tension [N]")
        ax[1].legend()
        for a in ax:
            a.grid(alpha=0.3)
        fig.tight_layout()
        files.append(out / "sweep.png")
        fig.savefig(files[-1], dpi=90)
        plt.close(fig)
    elif len(keys) == 2 and ok:
        xs = sorted({r[keys[0]] for r in ok})
        ys = sorted({r[keys[1]] for r in ok})
        z = np.full((len(ys), len(xs)), np.nan)
        for r in ok:
            z[ys.index(r[keys[1]]), xs.index(r[keys[0]])] = r["e_final"]
        fig, ax = plt.subplots(figsize=(6, 4.5))
        im = ax.pcolormesh(xs, ys, z, shading="nearest", cmap="coolwarm")
        fig.colorbar(im, ax=ax, label="final eccentricity")
        ax.set(xlabel=keys[0], ylabel=keys[1])
        fig.tight_layout()
        files.append(out / "sweep.png")
        fig.savefig(files[-1], dpi=90)
        plt.close(fig)
    elif ok:  # Monte Carlo: distributions
        fig, ax = plt.subplots(1, 2, figsize=(9, 3.5))
        ax[0].hist([r["e_final"] for r in ok], bins=30)
        ax[0].axvline(1.0, color="k", ls="--", lw=0.6)
        ax[0].set(xlabel="final eccentricity", ylabel="runs")
        ax[1].hist([r["max_tension_N"] for r in ok], bins=30)
        ax[1].axvline(ok[0]["strength_N"], color="r", ls="--", lw=0.8)
        ax[1].set(xlabel="max tension [N]")
        fig.tight_layout()
        files.append(out / "sweep.png")
        fig.savefig(files[-1], dpi=90)
        plt.close(fig)
    return files


@dataclass
class CorridorResult:
    """The corridor of one parameter: success for ``lower <= value <= upper`` (file units)."""

    key: str
    criterion: str
    lower: float | None
    upper: float | None
    #: the last failing values found just outside each edge (None where the scan range ends)
    outside_lower: float | None
    outside_upper: float | None
    scan: list[tuple[float, bool]]
    tolerance: float

    @property
    def width(self) -> float:
        """upper - lower: the corridor's width, a lower bound of it where an edge was not found."""
        return 0.0 if self.lower is None else float(self.upper - self.lower)

    @property
    def lower_found(self) -> bool:
        """Whether the lower edge was found (a failing value below it); False: the corridor goes on
        past the range's low end, and ``lower`` is that end, not an edge."""
        return self.outside_lower is not None

    @property
    def upper_found(self) -> bool:
        """Whether the upper edge was found (a failing value above it); False: ``upper`` is the
        range's high end."""
        return self.outside_upper is not None

    def as_dict(self) -> dict:
        return {"param": self.key, "criterion": self.criterion, "lower": self.lower, "upper": self.upper,
                "width": self.width, "outside_lower": self.outside_lower, "outside_upper": self.outside_upper,
                "lower_edge_found": self.lower_found if self.lower is not None else None,
                "upper_edge_found": self.upper_found if self.upper is not None else None,
                "tolerance": self.tolerance, "scan": [[v, ok] for v, ok in self.scan]}


def corridor(scenario: Scenario | str, key: str, lo: float, hi: float, *, n_scan: int = 9, tol: float | None = None,
             criterion: str = "within-limits", policy: str | None = None, overrides=None,
             progress: bool = False) -> CorridorResult:
    """Bracket and bisect the success interval of ``key`` (file units) within [lo, hi].

    The scan evaluates ``n_scan`` evenly spaced values; the success run that contains the scenario's
    own value (or else the widest) is refined at each edge by bisection between its last failing and
    first succeeding value until the bracket is narrower than ``tol`` (default (hi - lo) / 1000).
    Success means ``summary[CRITERIA[criterion]]``. Assumes one contiguous corridor near the edges.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"--criterion {criterion!r}: expected one of {', '.join(CRITERIA)}")
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ValueError(f"corridor range [{lo}, {hi}]: expected finite lo < hi")
    if n_scan < 3:
        raise ValueError("n_scan must be >= 3")
    if tol is not None:
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol) or tol <= 0:
            raise ValueError(f"--tol {tol!r}: the edge tolerance must be a finite number > 0 "
                             f"(in the parameter's file unit; default (HI - LO) / 1000)")
    scn = load_scenario(scenario, overrides)
    check_key(key, lo, flag="--param", source=scn.source)
    scn.replace(**{key: lo})  # validates the value
    tol = (hi - lo) / 1000.0 if tol is None else float(tol)
    flag = CRITERIA[criterion]
    from tether_env.simulate import simulate

    def ok(value: float) -> bool:
        try:
            return bool(simulate(scn.replace(**{key: float(value)}), policy=policy).summary[flag])
        except (ValueError, ScenarioError):
            return False

    values = np.linspace(lo, hi, n_scan)
    scan = []
    it = values
    if progress:
        from tqdm import tqdm

        it = tqdm(values, desc=f"corridor {key}", unit="run")
    for v in it:
        scan.append((float(v), ok(v)))
    runs = []  # (i_start, i_end) of consecutive successes
    i = 0
    while i < n_scan:
        if scan[i][1]:
            j = i
            while j + 1 < n_scan and scan[j + 1][1]:
                j += 1
            runs.append((i, j))
            i = j + 1
        else:
            i += 1
    if not runs:
        return CorridorResult(key, criterion, None, None, None, None, scan, tol)
    sec, _, field = key.partition(".")
    nominal = float(scn.raw.get(sec, {}).get(field, np.nan)) if scn.raw else np.nan
    containing = [r for r in runs if values[r[0]] <= nominal <= values[r[1]]]
    i0, i1 = containing[0] if containing else max(runs, key=lambda r: r[1] - r[0])

    def bisect(good: float, bad: float) -> tuple[float, float]:
        # bounded: the bracket halves each time, so MAX_BISECTIONS reaches any tolerance a float
        # can resolve; a tolerance below the float spacing would otherwise loop for ever
        for _ in range(MAX_BISECTIONS):
            if not abs(good - bad) > tol:
                break
            mid = 0.5 * (good + bad)
            if ok(mid):
                good = mid
            else:
                bad = mid
        return good, bad

    lower, out_lo = (float(values[i0]), None) if i0 == 0 else bisect(float(values[i0]), float(values[i0 - 1]))
    upper, out_hi = ((float(values[i1]), None) if i1 == n_scan - 1
                     else bisect(float(values[i1]), float(values[i1 + 1])))
    return CorridorResult(key, criterion, lower, upper, out_lo, out_hi, scan, tol)
