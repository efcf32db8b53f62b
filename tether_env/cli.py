"""The ``tether-aerocapture`` command."""

from __future__ import annotations

import argparse
import json
import sys

from tether_env.scenario import ScenarioError


def _fmt(v):
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.9g}"
    return str(v)


def _cmd_simulate(args) -> int:
    from tether_env.scenario import load_scenario
    from tether_env.simulate import simulate

    scn = load_scenario(args.scenario, args.set)
    result = simulate(scn, progress=args.progress)
    if args.out:
        from tether_env.plotting import plot_result

        result.save(args.out)
        files = plot_result(result, args.out)
        result.summary["plots"] = [str(f) for f in files]
        (__import__("pathlib").Path(args.out) / "summary.json").write_text(
            json.dumps(result.summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(result.summary))
    else:
        width = max(len(k) for k in result.summary)
        for k, v in result.summary.items():
            if k == "plots":
                continue
            print(f"{k:<{width}}  {_fmt(v)}")
        if args.out:
            print(f"{'written to':<{width}}  {args.out} (timeseries.npz, summary.json, PNG plots)")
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
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scenario value in the file's units, e.g. --set model.kind=lumped "
                        "(repeatable)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--out", metavar="DIR", help="write timeseries.npz, summary.json and PNG plots to DIR")
    p.add_argument("--progress", action="store_true", help="show a progress bar over simulated time")
    p.set_defaults(func=_cmd_simulate)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except ScenarioError as exc:
        print(f"tether-aerocapture: error: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        # invalid combinations found when building the model (e.g. a step above the stability limit)
        print(f"tether-aerocapture: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
