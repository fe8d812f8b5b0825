"""Build and run a Master from a script, no TOML: two first-order lags coupled both ways.

Run: .venv/bin/python examples/coupled_lags.py
"""

from __future__ import annotations

import math

from cosim import Component, Master, real


class Lag(Component):
    """dx/dt = (u - x) / tau, y = x; exact for an input held over the step."""

    def __init__(self, tau: float, x0: float) -> None:
        super().__init__([
            real("tau", "parameter", tau, "s", "time constant"),
            real("u", "input", 0.0, "m", "input"),
            real("y", "output", x0, "m", "output"),
        ])

    def _on_do_step(self, t: float, h: float) -> None:
        v = self._values
        v[2] = v[1] + (v[2] - v[1]) * math.exp(-h / v[0])


def main() -> None:
    master = Master(
        components={"fast": Lag(tau=0.1, x0=1.0), "slow": Lag(tau=1.0, x0=0.0)},
        connections=[("fast.y", "slow.u"), ("slow.y", "fast.u")],
        step_size=1e-3,
        rates={"slow": 10},          # the slow lag steps every 10 ms
    )
    rec = master.add_recorder(["fast.y", "slow.y"], decimation=100)
    master.initialize(start_time=0.0)
    master.run(until=2.0)
    for t, fast, slow in zip(rec.time, rec["fast.y"], rec["slow.y"], strict=True):
        print(f"t = {t:4.1f} s   fast.y = {fast:.4f}   slow.y = {slow:.4f}")
    snap = master.snapshot()          # keep the state, try something, come back
    master.run(until=3.0)
    master.restore(snap)
    print(f"restored to t = {master.time:.3f} s")


if __name__ == "__main__":
    main()
