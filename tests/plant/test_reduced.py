"""The reduced plant: fewer bodies, same interface, same physics where it matters."""

from __future__ import annotations

import pytest

from plant import LaelapsPlant
from plant.laelaps import GRAVITY, LEGS

from .helpers import run_pd, started, swing


def test_reduced_has_nine_bodies_and_the_full_one_twenty_one():
    assert len(LaelapsPlant(reduced=True).body_list()) == 9
    assert len(LaelapsPlant().body_list()) == 21


def test_reduced_keeps_the_mass():
    full, red = LaelapsPlant(), LaelapsPlant(reduced=True)
    m_full = sum(m for _, m, _, _ in full.mass_properties())
    m_red = sum(m for _, m, _, _ in red.mass_properties())
    assert m_red == pytest.approx(m_full, rel=1e-12)
    assert started(red).centre_of_mass() == pytest.approx(started(full).centre_of_mass(),
                                                           abs=2e-3)


def test_reduced_stance_carries_the_weight():
    plant = started(LaelapsPlant(reduced=True))
    run_pd(plant, 0.3)
    total = sum(plant.get(f"{leg}.toe.contact_force") for leg in LEGS)
    assert total == pytest.approx(plant.params.total_mass * GRAVITY, rel=5e-3)
    assert plant.get("LF.spring.extension") == 0.0  # no tendon in the reduced plant


def test_reduced_follows_the_full_plant_over_a_short_swing():
    out = []
    for reduced in (False, True):
        plant = started(LaelapsPlant(reduced=reduced))
        run_pd(plant, 0.15, swing(0.1, 20.0))
        out.append([plant.get(n) for n in ("body.x", "body.z", "body.pitch", "LF.hip.angle")])
    (x0, z0, p0, h0), (x1, z1, p1, h1) = out
    assert x1 == pytest.approx(x0, abs=5e-3)
    assert z1 == pytest.approx(z0, abs=2e-3)
    assert p1 == pytest.approx(p0, abs=5e-3)
    assert h1 == pytest.approx(h0, abs=5e-3)
