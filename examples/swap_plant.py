"""One controller, one ramp, three plants: the co-simulation does not care what the plant is.

The same LaelapsController, with the same connection code, trots up the 10 deg ramp on

- ``exudyn``: the reduced robot in Exudyn (``plant.LaelapsPlant(reduced=True)``),
- ``minimal``: the same robot in minimal coordinates (``plant.MinimalPlant``),
- ``fmu``: an FMI 2.0 co-simulation FMU opened with ``cosim.FmuComponent``. By default it
  is the minimal plant exported with pythonfmu (``examples/plant_fmu.py``) into a
  temporary folder, so its row must equal the minimal row exactly; ``--fmu PATH`` takes
  any plant FMU with the robot's variable names instead (``LF.hip.torque`` in,
  ``LF.hip.angle``, ``LF.hip.velocity``, ``body.x`` ... out).

Prints one row per plant: the body's x and yaw after ``--seconds``, how far its x ever
was from the minimal plant's (m), and the wall time (for the first minimal-coordinate
plant of a process it includes loading the plant's compiled equations).

Run: .venv/bin/python examples/swap_plant.py [--seconds 2] [--plants exudyn minimal fmu]
     [--fmu PATH]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from controller import LaelapsController
from cosim import Component, Master
from cosim.master import matching_connections
from plant import LaelapsPlant, MinimalPlant

RAMP = {"terrain": "ramp", "ramp_angle_deg": 10.0}
MINIMAL = {**RAMP, "rolling_toes": True, "internal_step": 0.00025}  # scenarios/plants/minimal
PLANTS = ("exudyn", "minimal", "fmu")
HERE = str(Path(__file__).resolve().parent)


def export_minimal(folder: Path) -> Path:
    """The minimal plant with the options of :data:`MINIMAL` as an FMU in ``folder``.

    Uses ``examples/plant_fmu.py``, beside this file (it needs pythonfmu).
    """
    if HERE not in sys.path:  # import the neighbour from wherever this file was started
        sys.path.insert(0, HERE)
    from plant_fmu import build_component_fmu

    return build_component_fmu("plant:MinimalPlant", MINIMAL, folder)


def trot(plant: Component, seconds: float) -> tuple[dict[str, np.ndarray], float]:
    """Run the controller on ``plant`` for ``seconds`` (s) at 1 kHz.

    Returns
    -------
    signals : dict of str to numpy.ndarray
        ``time`` (s), ``plant.body.x`` (m) and ``plant.body.yaw`` (rad) at every step.
    wall : float
        Wall time of the run, s (initialisation included).
    """
    components = {"plant": plant, "controller": LaelapsController()}
    links = (matching_connections(components, "controller", "plant")     # torques
             + matching_connections(components, "plant", "controller"))  # angles, speeds
    master = Master(components, links, step_size=1e-3)
    recorder = master.add_recorder(["plant.body.x", "plant.body.yaw"])
    began = time.perf_counter()
    master.initialize(0.0, seconds)
    master.run(seconds)
    wall = time.perf_counter() - began
    master.terminate()
    return recorder.arrays(), wall


def compare(plants: list[str], seconds: float, fmu: Path | None = None
            ) -> dict[str, tuple[dict[str, np.ndarray], float]]:
    """Each named plant's :func:`trot`, by name (``"fmu"``: ``fmu`` or a fresh export)."""
    with tempfile.TemporaryDirectory() as tmp:
        makers: dict[str, Callable[[], Component]] = {
            "exudyn": lambda: LaelapsPlant(**RAMP, reduced=True),
            "minimal": lambda: MinimalPlant(**MINIMAL),
        }
        if "fmu" in plants:
            from cosim import FmuComponent

            path = fmu or export_minimal(Path(tmp))
            makers["fmu"] = lambda: FmuComponent(path)
        return {name: trot(makers[name](), seconds) for name in plants}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="run length, s (default 2)")
    parser.add_argument("--plants", nargs="+", choices=PLANTS, default=list(PLANTS),
                        help="which plants (default all three)")
    parser.add_argument("--fmu", type=Path, default=None,
                        help="a plant FMU to run as 'fmu' (default: export the minimal plant)")
    args = parser.parse_args(argv)
    if not args.seconds > 0:
        parser.error(f"--seconds must be > 0, got {args.seconds}")
    if args.fmu is not None and not args.fmu.is_file():
        parser.error(f"--fmu {args.fmu}: no such file")
    runs = compare(args.plants, args.seconds, args.fmu)
    reference = runs["minimal"][0]["plant.body.x"] if "minimal" in runs else None
    print(f"trot up the 10 deg ramp, {args.seconds:g} s, the same controller on each plant:")
    print(f"| plant | body x after {args.seconds:g} s, m | yaw, rad | largest gap to the minimal "
          "plant's x, m | wall time, s |")
    print("|---|---|---|---|---|")
    for name, (signals, wall) in runs.items():
        x = signals["plant.body.x"]
        diff = "-" if reference is None else f"{np.abs(x - reference).max():.2g}"
        print(f"| {name} | {x[-1]:+.4f} | {signals['plant.body.yaw'][-1]:+.4f} | {diff} | "
              f"{wall:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
