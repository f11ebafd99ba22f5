"""The patch backing: a rigid flat disk through the needle's base that the skin's top meets once the needle is in.

Physics checked, on a large neo-Hookean block (a stand-in for the half-space): the backing adds nothing while it is
clear of the skin (no force on it); it touches when the needle is in to its base; and once its rim is on the skin
the needle and backing are one rigid punch of contact radius b, whose incremental stiffness is 2 E* b whatever the
profile inside the contact (Pharr, Oliver & Brotzen 1992: S = dF/d(delta) = 2 E* a for an axisymmetric rigid
punch), the backing's share of the force being the rest of the punch's. The signed distance of the union is the
smaller of the needle's and the plate's."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import half_space, plane_strain_modulus

from skinfem import events
from skinfem.needle import NUMPY, Backed, RoundedCone
from skinfem.simulation import run

TIP, LENGTH, BACKING = 0.02, 0.03, 0.1  # mm: a rounded cylinder 30 um long on a 100 um backing


def test_union_is_the_nearer_surface():
    needle = RoundedCone(TIP, TIP, LENGTH)
    shape = Backed(needle, BACKING)
    rho = np.array([0.0, 0.05, 0.05, 0.15, 0.15])
    zeta = np.array([-0.01, 0.02, 0.035, 0.02, 0.04])
    d = shape.sdf(rho, zeta, ops=NUMPY)
    assert d[0] == pytest.approx(0.01)  # below the tip: the needle's cap
    assert d[1] == pytest.approx(LENGTH - 0.02)  # beside the needle, under the plate: the plate's face
    assert d[2] == pytest.approx(LENGTH - 0.035)  # above the face: inside the plate
    assert d[3] == pytest.approx(np.hypot(0.15 - BACKING, LENGTH - 0.02))  # beyond the rim, below it: the rim
    assert d[4] == pytest.approx(0.15 - BACKING)  # beyond the rim, above the face: beside the plate


@pytest.fixture(scope="module")
def backed():
    s = half_space(depth=LENGTH + BACKING / 10, h=0.004, mu=1.0, alpha=2.0,
                   needle=dict(base_radius_mm=TIP, length_mm=LENGTH, backing_radius_mm=BACKING),
                   mesh=dict(fine_radius_mm=1.5 * BACKING, size_tip_mm=0.002),
                   solver=dict(dt_initial_s=0.00125, dt_max_s=0.00125))
    return s, run(s, None, log=lambda msg: None)


def test_the_backing_meets_the_skin_when_the_needle_is_in(backed):
    s, r = backed
    clear = [row for row in r.rows if row["needle_travel_mm"] <= LENGTH]
    assert clear and all(row["backing_force_N"] == 0.0 for row in clear)
    touch = next(e for e in events.detect(r.rows, s.skin.layers[0].thickness_mm) if e.name == "backing_contact")
    # the skin round the needle sinks in, so the face touches after the needle is in to its base, by at most the sink
    # at its rim: a flat punch of radius a at depth d lowers the surface at r by (2 d / pi) asin(a / r) (Boussinesq)
    sink = 2.0 * LENGTH / np.pi * np.arcsin(TIP / BACKING)
    assert LENGTH < touch.needle_travel_mm <= LENGTH + sink + 0.00125 + 1e-9
    for row in r.rows:
        assert 0.0 <= row["backing_force_N"] <= row["reaction_force_N"]
        assert row["support_reaction_N"] == pytest.approx(row["reaction_force_N"], rel=1e-6)


def test_needle_and_backing_stiffen_as_one_punch(backed):
    s, r = backed
    on = [row for row in r.rows if row["needle_travel_mm"] >= LENGTH + 0.004]
    assert len(on) >= 2
    a, b = on[0], on[-1]
    stiffness = (b["reaction_force_N"] - a["reaction_force_N"]) / (b["needle_travel_mm"] - a["needle_travel_mm"])
    assert stiffness / (2.0 * plane_strain_modulus(s.skin.layers[0]) * BACKING) == pytest.approx(1.0, abs=0.05)
    assert b["backing_force_N"] > 0.5 * b["reaction_force_N"]  # the plate carries most of the punch
