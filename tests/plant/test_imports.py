"""The minimal plant imports without Exudyn; the package still offers every plant."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)


def test_the_minimal_plant_imports_no_exudyn():
    done = _run("""
        import sys
        import plant.minimal
        from plant import MinimalPlant
        assert MinimalPlant is plant.minimal.MinimalPlant
        bad = sorted(m for m in sys.modules if m == "exudyn" or m.startswith("exudyn."))
        assert not bad, bad
        print("ok")
    """)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"


def test_the_package_still_offers_every_plant():
    import plant
    from plant import JointServo, LaelapsPlant, LegRig, MinimalPlant
    from plant.quadruped import LaelapsPlant as Quadruped
    from plant.rig import LegRig as Rig

    assert LaelapsPlant is Quadruped and LegRig is Rig
    assert {"LaelapsPlant", "LegRig", "MinimalPlant", "JointServo"} <= set(dir(plant))
    assert set(plant.__all__) <= set(dir(plant))
    assert JointServo.__name__ == "JointServo" and MinimalPlant.__name__ == "MinimalPlant"

