"""Copy an ``agents.evaluate --out DIR`` result into ``docs/results/<name>.json`` for the leaderboard.

    python docs/_scripts/import_results.py out/eval_v1/results.json v1_nominal

Keeps the run's description and every policy's summary; leaves out the per-episode rows, the
trajectories and the machine's timings (wall time, workers), so that a rerun of the same evaluation
writes the same file. Then ``python docs/_ext/leaderboard.py --write`` updates the README's table.
The four files and their commands (200 evaluation seeds each; ``P`` the main job's policies):

- ``v1_nominal``: the main job (``.ci/run``), ``--dispersions nominal``;
- ``v1_gram``: the same with ``--dispersions gram``;
- ``v1_nominal_flight``, ``v1_gram_flight``: ``--sensor-noise flight`` and
  ``select:agents/pretrained/select_v1_noisy`` added to ``P``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

RESULTS = Path(__file__).resolve().parents[1] / "results"
DROP = {"rows", "trajectories", "wall_s", "workers"}
DROP_SUMMARY = {"wall_s_per_episode"}


def slim(res: dict) -> dict:
    out = {k: v for k, v in res.items() if k not in DROP}
    out["summaries"] = {p: {k: v for k, v in s.items() if k not in DROP_SUMMARY} for p, s in res["summaries"].items()}
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    src, name = Path(argv[0]), argv[1]
    res = slim(json.loads(src.read_text()))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / f"{name}.json").write_text(json.dumps(res, indent=1, sort_keys=False) + "\n")
    print(f"wrote {RESULTS / (name + '.json')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
