"""Two trivial FMI 2.0 co-simulation FMUs for the master benchmark, built on the spot.

Each is the first-order lag of ``tests/cosim/fmu_sources`` (``dy/dt = k (u - y)``, stepped
exactly with ``u`` held; ``k = 1`` by default, so ``dy/dt = -y + u``), compiled with the
system C compiler against the FMI headers that ship with fmpy. Inputs ``u``, outputs
``y``; value references come from each FMU's ``modelDescription.xml``. Nothing here uses
:mod:`cosim`, so the FMUs can be stepped by hand through fmpy.

Importing this module raises ImportError when there is no C compiler (``$CC``, ``cc``
or ``gcc``), so a benchmark can skip its FMU rows.
"""

from __future__ import annotations

import sys
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[1]
if str(_ROOT) not in sys.path:
    sys.path.insert(0, str(_ROOT))

from tests.cosim.fmu_build import build_first_order, c_compiler  # noqa: E402

if c_compiler() is None:
    raise ImportError("benchmarks.fmu_pair needs a C compiler ($CC, cc or gcc) to build FMUs")

PAIR_NAMES = ("LagA", "LagB")


def build_fmu_pair(directory: Path) -> list[Path]:
    """Build the two lag FMUs (model identifiers ``LagA``, ``LagB``) into ``directory``.

    Parameters
    ----------
    directory : Path
        An existing or new folder; the ``.fmu`` files and the compiler's output go there.

    Returns
    -------
    list of Path
        The two ``.fmu`` files, A then B.
    """
    directory = Path(directory)
    return [build_first_order(directory, fmi_version=2, model_identifier=name)
            for name in PAIR_NAMES]


if __name__ == "__main__":  # build into a folder given on the command line
    target = Path(sys.argv[1] if len(sys.argv) > 1 else ".")
    for path in build_fmu_pair(target):
        print(path)
