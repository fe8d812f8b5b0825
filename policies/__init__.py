"""The shipped policies and their cards, as the package ``laelaps_data.policies``.

This file makes the folder a package, so that an installed wheel carries the ``.pt`` and
``.toml`` files and :func:`laelaps_data.policy_path` finds them (see :mod:`laelaps_data`).
"""
