"""The shipped scenarios, as the package ``laelaps_data.scenarios`` (see :mod:`laelaps_data`).

This file makes the folder a package, so that an installed wheel carries its TOML files
and :func:`laelaps_data.scenario_path` finds them, in a checkout and an install alike.
"""
