"""The reliability harness at full count: fuzzed scenarios, policies, checkpoints and FMUs.

Runs the generators of ``tests/reliability/`` (the same hypothesis strategies and the
same classification of outcomes) at the counts of ``docs/reliability.md``: the cases are
drawn first (hypothesis, derandomized, so every run draws the same cases), then each
runs in a pool of worker processes, in a folder of its own, under a per-case time limit
(``signal.alarm``; a case past it counts as a hang). Prints one table row per family:
cases, correct runs, one-line errors, and other outcomes (tracebacks, multi-line or
unnamed messages, hangs, half-written or left-behind files) with examples of each.

Run::

    .venv/bin/python benchmarks/reliability.py            # full counts (a few minutes)
    .venv/bin/python benchmarks/reliability.py --scale 0.1   # a tenth of every count
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:
    sys.path.insert(0, str(_ROOT))

from hypothesis import HealthCheck, Phase, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests.cosim.fmu_build import c_compiler  # noqa: E402
from tests.reliability import test_fmu_faults as faults  # noqa: E402
from tests.reliability import test_fuzz_fmus as fmus  # noqa: E402
from tests.reliability import test_fuzz_policies as policies  # noqa: E402
from tests.reliability import test_fuzz_scenarios as scenarios  # noqa: E402

CORRECT, ERROR, OTHER = "correct", "one-line error", "other"


@dataclass(frozen=True)
class Family:
    """One row of the table: a name, the strategy of its cases, how to run one, a count."""

    name: str
    strategy: Callable[[], st.SearchStrategy[Any]]
    runner: str
    count: int


FAMILIES = (
    Family("scenario files + --set", scenarios.scenario_cases, "scenario", 1000),
    Family("policy/checkpoint files (load_policy, load_checkpoint, check_fits)",
           lambda: policies.policy_cases("load"), "policy", 250),
    Family("policy files (laelaps evaluate)", lambda: policies.policy_cases("cli"), "policy",
           16),
    Family("FMU files (cosim.FmuComponent)", lambda: fmus.fmu_cases("component"), "fmu", 120),
    Family("FMU files (laelaps info)", lambda: fmus.fmu_cases("cli"), "fmu", 60),
    Family("FMU faults mid-run (cosim.Master)", lambda: faults.fault_cases("library"),
           "fault", 160),
    Family("FMU faults mid-run (laelaps run)", lambda: faults.fault_cases("cli"), "fault", 80),
)

RUNNERS: dict[str, Callable[[Any, Path], Any]] = {
    "scenario": scenarios.run_scenario_case, "policy": policies.run_policy_case,
    "fmu": fmus.run_fmu_case, "fault": faults.run_fault_case,
}


def draw_cases(strategy: st.SearchStrategy[Any], count: int) -> list[Any]:
    """``count`` cases of ``strategy`` (fewer if it has fewer), the same on every run."""
    cases: list[Any] = []

    @settings(max_examples=count, database=None, derandomize=True, deadline=None,
              phases=[Phase.generate], suppress_health_check=list(HealthCheck))
    @given(case=strategy)
    def collect(case: Any) -> None:
        cases.append(case)

    collect()
    return cases


class CaseTimeout(Exception):
    """A case ran past its time limit."""


def _alarm(signum: int, frame: Any) -> None:
    raise CaseTimeout


def run_one(runner: str, case: Any, scratch: str, index: int,
            limit: int) -> tuple[int, str, str, float]:
    """Run one case in a worker: (index, kind, detail, seconds); the folder is removed."""
    folder = Path(scratch) / f"case-{index}"
    start = time.perf_counter()
    signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(limit)
    try:
        outcome = RUNNERS[runner](case, folder)
        kind, detail = outcome.kind, outcome.detail
    except CaseTimeout:
        kind, detail = OTHER, f"hang: still running after {limit} s"
    except BaseException as exc:  # noqa: BLE001 - the harness itself must not die
        kind, detail = OTHER, f"harness: {type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
    shutil.rmtree(folder, ignore_errors=True)
    detail = detail.replace(str(folder.resolve()), "CASE").replace(str(folder), "CASE")
    return index, kind, detail, time.perf_counter() - start


def _warm(runner: str) -> None:
    """Build a family's base files once in a worker (the FMUs' compile, the policy)."""
    if runner == "policy":
        policies.base_policy()
        policies.base_checkpoint()
    elif runner == "fmu":
        fmus.base_fmu(2)
        fmus.base_fmu(3)
    elif runner == "fault":
        faults.faulty_fmu(2)
        faults.faulty_fmu(3)


def run_family(family: Family, count: int, workers: int, limit: int,
               scratch: Path) -> dict[str, Any]:
    """Draw and run one family's cases; the row of the table, with examples."""
    t0 = time.perf_counter()
    cases = draw_cases(family.strategy(), count)
    drawn = time.perf_counter() - t0
    results: list[tuple[int, str, str, float]] = []
    ctx = get_context("spawn")
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_warm,
                             initargs=(family.runner,)) as pool:
        futures = [pool.submit(run_one, family.runner, case, str(scratch), i, limit)
                   for i, case in enumerate(cases)]
        for i, future in enumerate(futures):
            try:
                results.append(future.result())
            except BrokenProcessPool:
                results.append((i, OTHER, "a worker process died (crash)", 0.0))
    kinds = Counter(kind for _, kind, _, _ in results)
    others = [(cases[i], f"[{kind}] {detail}") for i, kind, detail, _ in results
              if kind not in (CORRECT, ERROR)]
    errors = Counter(detail.split(": ", 1)[-1][:70] for _, kind, detail, _ in results
                     if kind == ERROR)
    return {"family": family.name, "cases": len(cases), "correct": kinds[CORRECT],
            "errors": kinds[ERROR], "other": len(others), "others": others,
            "distinct": len({d for _, k, d, _ in results if k == ERROR}),
            "slowest": max((s for *_, s in results), default=0.0),
            "wall": time.perf_counter() - t0, "drawn": drawn, "top_errors": errors}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0,
                        help="multiply every family's count (default 1: the full counts)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes (2)")
    parser.add_argument("--timeout", type=int, default=60, help="per-case limit, s (60)")
    parser.add_argument("--only", default=None, help="run the families whose name has this")
    args = parser.parse_args(argv)
    os.environ.setdefault("MPLBACKEND", "Agg")
    t0 = time.perf_counter()
    rows = []
    with tempfile.TemporaryDirectory(prefix="reliability-") as tmp:
        for family in FAMILIES:
            if args.only and args.only not in family.name:
                continue
            if family.runner in ("fmu", "fault") and c_compiler() is None:
                print(f"skipped {family.name}: {fmus.NO_COMPILER}")
                continue
            count = max(1, round(family.count * args.scale))
            row = run_family(family, count, args.workers, args.timeout, Path(tmp))
            rows.append(row)
            print(f"  {row['family']}: {row['cases']} cases in {row['wall']:.1f} s "
                  f"(slowest case {row['slowest']:.1f} s)", flush=True)
    print()
    print("| family | cases | correct runs | one-line errors | other outcomes |")
    print("|---|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['family']} | {r['cases']} | {r['correct']} | {r['errors']} "
              f"({r['distinct']} distinct) | {r['other']} |")
    print(f"\nwall time {time.perf_counter() - t0:.0f} s, {args.workers} workers, "
          f"per-case limit {args.timeout} s")
    for r in rows:
        print(f"\n{r['family']}: most frequent one-line errors")
        for text, n in r["top_errors"].most_common(5):
            print(f"  {n:4d}  {text}")
        for kind, n in Counter(d.split("] ", 1)[0][1:] for _, d in r["others"]).items():
            print(f"  {n:4d}  other outcomes of kind: {kind}")
        for case, detail in r["others"][:10]:
            print(f"  OTHER  {detail}\n         case: {case!r}")
    return 1 if any(r["other"] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
