"""Run a scenario file from Python and read what it recorded.

A scenario file (TOML, docs/scenarios.md) names the components, their connections, the
step, the stop time and what to record. ``cosim.scenario.read_scenario`` reads and checks
it, ``Scenario.with_stop_time`` shortens it, ``Scenario.build`` makes the
``cosim.Master`` (``cosim.load_scenario(path)`` does both at the file's own stop time);
``master.recorder`` holds the ``[record]`` signals: ``recorder["plant.body.x"]`` is one
numpy array, ``recorder.arrays()`` all of them with ``"time"``, and ``to_csv`` /
``to_npz`` write them to a file.

Prints the start, end, smallest, largest and mean of a few signals (their units from
the components' model descriptions) and the path of the CSV of every recorded signal.

Run: .venv/bin/python examples/run_scenario.py [scenarios/flat_trot.toml] [--stop-time 1]
     [--signals plant.body.x 'plant.*.toe.contact_force'] [--out runs/run_scenario]
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
import time
from pathlib import Path

from cosim import ConfigurationError
from cosim.scenario import read_scenario

FLAT_TROT = Path(__file__).resolve().parents[1] / "scenarios" / "flat_trot.toml"
DEFAULT_SIGNALS = ["plant.body.x", "plant.body.z", "plant.body.yaw", "controller.*.hip.torque"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path, nargs="?", default=FLAT_TROT,
                        help="scenario file (default scenarios/flat_trot.toml)")
    parser.add_argument("--stop-time", type=float, default=1.0,
                        help="run until this time, s (default 1; 0: the file's own stop time)")
    parser.add_argument("--signals", nargs="+", default=DEFAULT_SIGNALS,
                        help="recorded signals to summarise, names or globs")
    parser.add_argument("--out", type=Path, default=Path("runs/run_scenario"),
                        help="folder of the CSV (default runs/run_scenario)")
    args = parser.parse_args(argv)
    if not args.stop_time >= 0:
        parser.error(f"--stop-time must be >= 0 s, got {args.stop_time}")
    try:
        scenario = read_scenario(args.scenario)
        if args.stop_time > 0:
            scenario = scenario.with_stop_time(args.stop_time, key="--stop-time")
        master = scenario.build()
    except ConfigurationError as exc:  # one line: the file, the key, what was expected
        print(f"error: {exc}", file=sys.stderr)
        return 2

    began = time.perf_counter()
    master.initialize(scenario.start_time, scenario.stop_time)
    master.run(scenario.stop_time)
    wall = time.perf_counter() - began
    master.terminate()
    recorder = master.recorder
    print(f"{scenario.name}: {scenario.stop_time - scenario.start_time:g} s simulated in "
          f"{wall:.1f} s; {len(recorder)} rows of {len(recorder.names)} signals")

    print("| signal | unit | start | end | min | max | mean |")
    print("|---|---|---|---|---|---|---|")
    for pattern in args.signals:
        names = fnmatch.filter(recorder.names, pattern)
        if not names:
            print(f"| {pattern} | (not recorded) | | | | | |")
        for name in names:
            v = recorder[name]
            unit = master.variable(name).unit or "-"
            print(f"| {name} | {unit} | {v[0]:+.4g} | {v[-1]:+.4g} | {v.min():+.4g} | "
                  f"{v.max():+.4g} | {v.mean():+.4g} |")
    path = recorder.to_csv(args.out / f"{scenario.name}.csv")
    print(f"every recorded signal: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
