"""Where the shipped scenarios and policies are, for the learning layer.

The locating is :mod:`laelaps_data`'s, the one place that finds the shipped files (with
:mod:`importlib.resources`, in a checkout and an installed wheel alike). It is a package
of its own because importing this one loads torch, and the command line finds the
presets without it; this module gives its helpers to :mod:`agent.env`, the gymnasium
registration and users under the names they import.
"""

from __future__ import annotations

from laelaps_data import data_root, policies_dir, policy_path, scenario_path, scenarios_dir

__all__ = ["data_root", "policies_dir", "policy_path", "scenario_path", "scenarios_dir"]
