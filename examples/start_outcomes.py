"""Which starts do policies fail from? Exact evaluations (``--episodes all``) side by side.

For each ``evaluation.json`` (a ``laelaps evaluate`` folder, or the file itself) made
with ``--episodes all``, print the exact success rate, the ends within the drift limit,
the reasons the other episodes ended, and when they ended. With two or more, also print,
for each pair, how many starts both fail from against the count expected if their
failures fell on the starts independently (``fails_a * fails_b / starts``): far more
shared failures than that say the hard starts are hard for every policy, so choosing,
averaging or voting among these policies cannot lift the rate much.

A seeded evaluation is read by its episodes' ``start_steps`` (each start once), with a
note of how many distinct starts it held.

Run: .venv/bin/python examples/start_outcomes.py EVAL [EVAL ...] [--drift-limit 0.05]
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from itertools import combinations
from pathlib import Path
from typing import Any

#: End times (s) the failures are counted between.
TIME_BINS = (0.0, 2.0, 5.0, 10.0, 15.0, 20.0, float("inf"))


def load(path: Path) -> dict[str, Any]:
    """The report of an evaluation folder or file, with its outcome per start."""
    file = path / "evaluation.json" if path.is_dir() else path
    try:
        report = json.loads(file.read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"start_outcomes: cannot read {file}: {exc}") from None
    episodes = report.get("episode")
    if not isinstance(episodes, list) or not episodes:
        raise SystemExit(f"start_outcomes: {file} holds no episodes (a laelaps evaluate report?)")
    if any(e.get("start_steps") is None for e in episodes):
        raise SystemExit(f"start_outcomes: {file}: its episodes do not record start_steps "
                         f"(made before they did); evaluate again")
    by_start = {}
    for e in episodes:
        by_start.setdefault(e["start_steps"], e)      # a repeated start is the same episode
    return {"name": str(file.parent if file.name == "evaluation.json" else file),
            "policy": Path(str(report.get("policy", "?"))).name,
            "exact": bool(report.get("all_starts")), "by_start": by_start,
            "episodes": len(episodes)}


def outcome(record: dict[str, Any], drift_limit: float) -> dict[str, Any]:
    """Counts of one evaluation, per distinct start."""
    runs = list(record["by_start"].values())
    wins = [e for e in runs if e["success"]]
    fails = [e for e in runs if not e["success"]]
    times = [0] * (len(TIME_BINS) - 1)
    for e in fails:
        t = e.get("sim_time") or 0.0
        times[next(i for i in range(len(times)) if t < TIME_BINS[i + 1])] += 1
    return {"starts": len(runs), "successes": len(wins),
            "on_target": sum(e["drift"] is not None and abs(e["drift"]) <= drift_limit
                             for e in wins),
            "reasons": Counter(str(e.get("reason")) for e in fails), "end_times": times}


def shared_failures(a: dict[str, Any], b: dict[str, Any]) -> tuple[int, float, int]:
    """(starts both fail from, the count expected if independent, starts both ran)."""
    common = set(a["by_start"]) & set(b["by_start"])
    fa = {s for s in common if not a["by_start"][s]["success"]}
    fb = {s for s in common if not b["by_start"][s]["success"]}
    return len(fa & fb), len(fa) * len(fb) / max(len(common), 1), len(common)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("evaluations", nargs="+", type=Path, metavar="EVAL")
    parser.add_argument("--drift-limit", type=float, default=0.05, metavar="M",
                        help="lateral drift that counts as on target, m (default 0.05)")
    args = parser.parse_args(argv)
    if not args.drift_limit > 0:
        print(f"start_outcomes: --drift-limit must be > 0 m, got {args.drift_limit}",
              file=sys.stderr)
        return 2
    records = [load(p) for p in args.evaluations]
    bins = ", ".join(f"<{t:g}" for t in TIME_BINS[1:-1]) + ", later"
    for r in records:
        o = outcome(r, args.drift_limit)
        kind = ("exact: every start" if r["exact"] else
                f"seeded: {r['episodes']} episodes, {o['starts']} distinct starts")
        reasons = ", ".join(f"{n} {k}" for k, n in o["reasons"].most_common())
        print(f"{r['policy']} ({r['name']}; {kind})")
        rate = o["successes"] / o["starts"]
        print(f"  reached the end {o['successes']}/{o['starts']} ({rate:.3f}), "
              f"{o['on_target']} within {args.drift_limit:g} m; failures: {reasons or 'none'}")
        print(f"  failures by end time (s; {bins}): {o['end_times']}")
    for a, b in combinations(records, 2):
        both, expected, common = shared_failures(a, b)
        print(f"{a['policy']} & {b['policy']}: both fail from {both} of {common} starts "
              f"(independent failures would share {expected:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
