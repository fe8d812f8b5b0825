"""The FMI project's Reference FMUs in our Master against fmpy.simulate_fmu: one table.

Builds the Reference FMUs (github modelica/Reference-FMUs, a local checkout; nothing is
downloaded) for FMI 2.0 and FMI 3.0 with cmake and the system C compiler, runs every
co-simulation model in a :class:`cosim.Master` and under ``fmpy.simulate_fmu`` on the same
step, and compares every output at every communication point (the comparison of
``tests/cosim/test_reference_fmus.py``)::

    REFERENCE_FMUS_SOURCE=/path/to/Reference-FMUs .venv/bin/python benchmarks/reference_fmus.py
    .venv/bin/python benchmarks/reference_fmus.py --source /path/to/Reference-FMUs --build DIR
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:
    sys.path.insert(0, str(_ROOT))

from tests.cosim.test_reference_fmus import (  # noqa: E402
    MODELS,
    SOURCE_ENV,
    Comparison,
    build_reference_fmus,
    compare,
    missing_tools,
)


def _row(c: Comparison) -> list[str]:
    if c.error is not None:
        return [c.model, str(c.fmi), "-", "-", "-", "-", c.error]
    outcome = c.outcome
    if c.stopped_by is not None and c.fmpy_end != c.ours_end:
        outcome += f" (fmpy: stopped at t = {c.fmpy_end:.6g} s)"
    if c.mismatch is not None:
        outcome += f"; first difference: {c.mismatch}"
    compared = f"{len(c.outputs)} ({c.values} values)"
    if c.not_compared:
        compared += f", not {', '.join(c.not_compared)}"
    common = min(c.ours_points, c.fmpy_points)
    if c.bit_equal:
        equal = "yes"
    elif c.mismatch is None:       # equal where both have a point, not as many points
        equal = f"yes at the {common} common points (fmpy has {c.fmpy_points})"
    else:
        equal = "no"
    return [c.model, str(c.fmi), f"{c.steps} x {c.step:g} s", compared,
            f"{c.max_abs_diff:.3g}", equal, outcome]


def table(rows: list[list[str]]) -> str:
    head = ["model", "FMI", "steps", "outputs compared", "max abs difference",
            "equal bit for bit", "outcome"]
    lines = [head, ["---"] * len(head), *rows]
    return "\n".join("| " + " | ".join(cells) + " |" for cells in lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=os.environ.get(SOURCE_ENV),
                        help=f"a checkout of modelica/Reference-FMUs (default: ${SOURCE_ENV})")
    parser.add_argument("--build", type=Path, default=None,
                        help="build folder (default: a temporary folder, removed after)")
    args = parser.parse_args(argv)
    if (why := missing_tools(args.source)) is not None:
        print(why.replace("pytest tests/cosim/test_reference_fmus.py",
                          ".venv/bin/python benchmarks/reference_fmus.py"), file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="reference-fmus-") as scratch:
        fmus = build_reference_fmus(args.source, args.build or scratch)
        rows = [_row(compare(fmus[v] / f"{m}.fmu", v))
                for v, models in MODELS.items() for m in models]
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
