"""The ``tether-aerocapture`` command."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from tether_env.scenario import ScenarioError


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


#: the files ``simulate --out`` writes (besides the plots, tether_env.plotting.PLOT_FILES)
SIMULATE_FILES = ("timeseries.npz", "summary.json")
#: the files ``sweep --out`` writes (the rows, the record of its arguments, the plot)
SWEEP_FILES = ("sweep.csv", "sweep.json", "sweep.png")


def prepare_out_dir(out: str | Path, flag: str = "--out", owned: tuple = (), overwrite: bool | None = None
                    ) -> Path:
    """Check an output folder before any computing: create it, and make sure a file can be written
    there (ValueError naming ``flag`` otherwise). With ``overwrite`` not None, a non-empty folder
    is refused unless ``overwrite``, and then only the ``owned`` files in it are removed (so that a
    run never leaves an earlier run's files beside its own)."""
    import tempfile

    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {out}: exists and is not a folder")
    if overwrite is not None and path.is_dir():
        entries = sorted(p.name for p in path.iterdir())
        if entries and not overwrite:
            shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
            raise ValueError(f"{flag} {out}: the folder is not empty ({len(entries)} entries: {shown}); "
                             f"choose an empty or new folder, or pass --overwrite to replace this "
                             f"command's files there")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-check-"):
            pass
    except OSError as exc:
        raise ValueError(f"{flag} {out}: cannot write there ({exc.strerror or exc})") from None
    if overwrite:
        for name in owned:
            f = path / name
            if f.is_file() or f.is_symlink():
                f.unlink()
    return path


def _cmd_simulate(args) -> int:
    from tether_env.plotting import PLOT_FILES
    from tether_env.scenario import load_scenario
    from tether_env.simulate import dumps_json, simulate

    if args.out is not None and not args.out.strip():
        raise ValueError("--out '': expected a folder (leave --out out to write nothing)")
    scn = load_scenario(args.scenario, args.set)
    if args.out:  # before the run: a refused or unwritable folder must not cost a simulation
        prepare_out_dir(args.out, owned=SIMULATE_FILES + PLOT_FILES, overwrite=args.overwrite)
    result = simulate(scn, policy=args.policy, progress=args.progress)
    if args.out:
        from tether_env.plotting import plot_result

        result.save(args.out)
        skipped: dict = {}
        files = plot_result(result, args.out, skipped=skipped)
        result.summary["plots"] = [str(f) for f in files]
        result.summary["plots_skipped"] = skipped
        (__import__("pathlib").Path(args.out) / "summary.json").write_text(
            dumps_json(result.summary, indent=2) + "\n")
    if args.json:
        print(dumps_json(result.summary))
    else:
        width = max(len(k) for k in result.summary)
        for k, v in result.summary.items():
            if k in ("plots", "plots_skipped"):
                continue
            print(f"{k:<{width}}  {_fmt(v)}")
        if args.out:
            names = ", ".join(Path(f).name for f in result.summary["plots"])
            print(f"{'written to':<{width}}  {args.out} (timeseries.npz, summary.json, {names})")
            for name, why in result.summary["plots_skipped"].items():
                print(f"{'not plotted':<{width}}  {name}: {why}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="tether-aerocapture",
        description="Simulator of tethered aerocapture (orbiter + tether + probe) at Mars.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("simulate", help="fly a scenario through its atmospheric pass",
                       description="Run SCENARIO from the approach hyperbola until the centre of mass "
                                   "is back at its initial radius outbound (plus run.settle_time_s).")
    p.add_argument("scenario", help="scenario YAML file, or a name in configs/scenarios "
                                    "(paper_table1, paper_calibrated, paper_thermal, ...)")
    _add_set(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", metavar="DIR", help="write timeseries.npz, summary.json and PNG plots to DIR "
                                                "(an empty or new folder, unless --overwrite)")
    p.add_argument("--overwrite", action="store_true",
                   help="--out may be a non-empty folder: replace this command's files there (others are kept)")
    p.add_argument("--progress", action="store_true", help="show a progress bar over simulated time")
    _add_policy(p)
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("sweep", help="grid or Monte Carlo runs of any scenario keys",
                       description="Run a grid over --param axes (cartesian product) and/or Monte Carlo "
                                   "samples of a dispersion set; write sweep.csv and plots.")
    p.add_argument("scenario")
    p.add_argument("--param", action="append", default=[], metavar="KEY=START:STOP:N",
                   help="an axis in the file's units, e.g. approach.initial_radius_km=3650:3660:11 (repeatable)")
    p.add_argument("--dispersions", choices=dispersion_names(), help="Monte Carlo dispersion set")
    p.add_argument("--samples", type=positive_int, default=0, help="Monte Carlo samples (per grid point)")
    p.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    _add_set(p)
    p.add_argument("--executor", choices=("process", "serial", "dask"), default="process",
                   help="local process pool (default), serial, or a Dask cluster (--address, else a local one)")
    p.add_argument("--address", default=None, help="dask: the scheduler address of an existing cluster, e.g. tcp://head:8786")
    p.add_argument("--workers", type=positive_int, default=None, help="pool size (default: all cores)")
    p.add_argument("--out", metavar="DIR", default="out/sweep",
                   help="where sweep.csv (a row per finished run, written as it finishes) and plots go")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows already in DIR/sweep.csv and run only the missing points (the same "
                        "arguments only: DIR/sweep.json records them)")
    p.add_argument("--overwrite", action="store_true",
                   help="DIR may be a non-empty folder: replace this command's files there (others are kept)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON")
    _add_policy(p)
    p.set_defaults(func=_cmd_sweep)

    p = sub.add_parser("corridor", help="the capture corridor of one entry parameter",
                       description="Bracket and bisect the interval of --param over which the policy "
                                   "captures (criterion) and report its width.")
    p.add_argument("scenario")
    p.add_argument("--param", default="approach.initial_radius_km", help="the entry parameter (file units)")
    p.add_argument("--range", nargs=2, type=float, metavar=("LO", "HI"), required=True,
                   help="the search interval in the parameter's file unit")
    p.add_argument("--scan", type=positive_int, default=9, help="scan points before bisection")
    p.add_argument("--tol", type=_positive_float, default=None,
                   help="edge tolerance, > 0 (default: range / 1000)")
    p.add_argument("--criterion", choices=("within-limits", "bound", "capture"), default="within-limits",
                   help="within-limits: bound orbit, tension <= strength, temperature <= melting")
    _add_set(p)
    p.add_argument("--json", action="store_true")
    _add_policy(p)
    p.set_defaults(func=_cmd_corridor)

    p = sub.add_parser("reproduce", help="regenerate the paper's section V: figures and a claims report",
                       description="Run the paper's studies (Figs. 4-15) and write PNG figures and report.md.")
    p.add_argument("--out", metavar="DIR", default="docs/reproduction", help="output directory")
    p.add_argument("--quick", action="store_true", help="a reduced set (a minute or two)")
    p.set_defaults(func=_cmd_reproduce)
    return parser


def _cmd_reproduce(args) -> int:
    from tether_env.reproduce import reproduce

    if not str(args.out).strip():
        raise ValueError("--out '': expected a folder")
    path = reproduce(args.out, quick=args.quick)
    print(f"report: {path}")
    return 0


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (for --workers, --episodes, ...)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{v} must be >= 1")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text} must be a finite number > 0")
    return v


def dispersion_names() -> list[str]:
    from tether_env.dispersions import names

    return names()


def _add_set(p) -> None:
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value in the file's units, e.g. --set model.kind=lumped "
                        "(repeatable)")


def _add_policy(p) -> None:
    p.add_argument("--policy", default="passive",
                   help="reel policy: passive (default), rate:<m/s>, tension:<N>, schedule:<file.yaml>, "
                        "open-loop-optimized, tension-setpoint, npc, ppo:<run dir> (agents/registry.py)")


def _cmd_sweep(args) -> int:
    from tether_env import studies
    from tether_env.simulate import dumps_json

    if args.resume and args.overwrite:
        raise ValueError("sweep: --resume and --overwrite: choose one (go on with the earlier rows, or replace them)")
    if not str(args.out).strip():
        raise ValueError("--out '': expected a folder")
    # before any run: an earlier sweep's rows are not replaced without --overwrite (nor resumed
    # without --resume), as simulate --out
    prepare_out_dir(args.out, owned=SWEEP_FILES, overwrite=None if args.resume else args.overwrite)
    path = Path(args.out) / "sweep.csv"
    try:
        rows = studies.sweep(args.scenario, args.param, dispersions=args.dispersions, samples=args.samples,
                             seed=args.seed, policy=args.policy, executor=args.executor, workers=args.workers,
                             progress=not args.json, overrides=args.set, address=args.address, csv_path=path,
                             resume=args.resume, overwrite=args.overwrite)
    except studies.SweepInterrupted as exc:
        print(f"tether-aerocapture: {exc}", file=sys.stderr)
        return 128 + int(exc.signum)
    plots = studies.plot_sweep(rows, args.param, args.out)
    if args.json:
        print(dumps_json(rows))
    else:
        print(f"{len(rows)} runs -> {path}" + (f", {', '.join(map(str, plots))}" if plots else ""))
        for r in rows[:20]:
            print("  " + ", ".join(f"{k}={_fmt(v)}" for k, v in r.items()
                                   if k in (*r.keys() - set(studies.SUMMARY_FIELDS), "outcome", "e_final",
                                            "max_tension_N")))
    return 0


def _cmd_corridor(args) -> int:
    from tether_env import studies

    res = studies.corridor(args.scenario, args.param, args.range[0], args.range[1], n_scan=args.scan,
                           tol=args.tol, criterion=args.criterion, policy=args.policy, overrides=args.set,
                           progress=not args.json)
    if args.json:
        from tether_env.simulate import dumps_json

        print(dumps_json(res.as_dict()))
    elif res.lower is None:
        print(f"no {args.criterion} corridor for {args.param} in [{args.range[0]:g}, {args.range[1]:g}] "
              f"({len(res.scan)} scanned values all fail)")
    else:
        lo = f"{res.lower:.6g}" + ("" if res.lower_found else " (no edge found: the range's low end still succeeds)")
        hi = f"{res.upper:.6g}" + ("" if res.upper_found else " (no edge found: the range's high end still succeeds)")
        both = res.lower_found and res.upper_found
        print(f"{args.criterion} corridor of {args.param}: from {lo} to {hi}, width "
              f"{'' if both else 'at least '}{res.width:.6g} (edges to {res.tolerance:g})")
        if not both:
            print("  the corridor goes on past the end of --range: widen --range to find its edge")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command == "sweep" and bool(args.samples) != bool(args.dispersions):
        parser.error("sweep: --samples N and --dispersions SET go together (Monte Carlo draws of a dispersion set)"
                     if args.samples else "sweep: --dispersions SET needs --samples N, the number of draws")
    try:
        return args.func(args)
    except ScenarioError as exc:
        print(f"tether-aerocapture: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        # invalid combinations found when building the model (a step above the stability limit),
        # bad --policy / --param specs
        print(f"tether-aerocapture: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
