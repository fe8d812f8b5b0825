"""The agent package's public names and its dependency rule (cosim only)."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import agent

ROOT = Path(__file__).resolve().parents[2]
MINE = ("__init__.py", "ddpg.py", "train.py", "checkpoint.py", "logging.py", "parallel.py")


def test_public_names():
    for name in ("DDPG", "DDPGConfig", "TrainConfig", "train", "load_policy", "export_policy",
                 "CheckpointError", "UnitActions", "gym_env_factory"):
        assert hasattr(agent, name), name


def test_imports_only_cosim_among_project_packages():
    for name in MINE:
        tree = ast.parse((ROOT / "agent" / name).read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                roots = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                roots = [node.module.split(".")[0]]
            else:
                continue
            assert not set(roots) & {"plant", "controller", "laelaps"}, (name, roots)


def test_importing_agent_loads_no_robot_package():
    code = ("import sys, agent, agent.train, agent.parallel; "
            "bad = sorted({m.split('.')[0] for m in sys.modules} & "
            "{'plant', 'controller', 'laelaps', 'exudyn'}); print(bad); assert not bad")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
