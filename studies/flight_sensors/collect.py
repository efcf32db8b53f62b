"""Merge python -m agents.evaluate --out results (results.json) into one compact file: the summaries and the
per-seed verdicts, without the trajectories.

    python studies/flight_sensors/collect.py OUT.json RUN_DIR [RUN_DIR ...]
"""

import json
import sys
from pathlib import Path

KEEP = ("seed", "outcome", "within_limits", "eccentricity", "peak_tension_over_strength")


def main(out: str, runs: list[str]) -> None:
    merged: dict = {"runs": [], "summaries": {}, "rows": {}}
    for run in runs:
        res = json.loads((Path(run) / "results.json").read_text())
        merged["runs"].append({k: res[k] for k in ("scenario", "dispersions", "model", "seeds", "episodes",
                                                   "workers", "wall_s", "sensor_noise", "ceiling_file",
                                                   "held_ceiling_file")})
        for p, s in res["summaries"].items():
            merged["summaries"].setdefault(p, s)
        for p, rows in res["rows"].items():
            merged["rows"].setdefault(p, [{k: round(r[k], 6) if isinstance(r[k], float) else r[k] for k in KEEP}
                                          for r in rows])
    Path(out).write_text(json.dumps(merged, separators=(",", ":")) + "\n")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
