"""Needle signed distances: zero on the profile, exact distance outside (against a densely sampled profile),
negative inside, unit gradient, and the rounded cone's cap tangent to its flanks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skinfem.needle import NUMPY, Frustum, RoundedCone

SHAPES = [RoundedCone(0.02, 0.1, 0.6), RoundedCone(0.005, 0.1, 0.6), Frustum(0.02, 0.1, 0.6), Frustum(0.005, 0.1, 0.6)]


def profile(shape, n=200001) -> np.ndarray:
    """Points (rho, zeta) densely along the needle's outline from the axis to the base."""
    return shape.outline(n)


def test_outline_lies_on_the_shape_and_reaches_the_base():
    for shape in SHAPES:
        p = shape.outline(1001)
        assert p[0, 0] == pytest.approx(0.0) and p[0, 1] == pytest.approx(0.0, abs=1e-15)
        assert p[-1] == pytest.approx([shape.base_radius, shape.length], rel=1e-9)
        assert np.all(np.diff(p[:, 1]) >= -1e-15)


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_distance_outside_and_sign_inside(shape):
    rng = np.random.default_rng(3)
    pts = np.c_[rng.uniform(0, 0.12, 400), rng.uniform(-0.05, 0.3, 400)]
    g = shape.sdf(pts[:, 0], pts[:, 1], ops=NUMPY)
    prof = profile(shape)
    for (r, z), gi in zip(pts, g):
        d = np.min(np.hypot(prof[:, 0] - r, prof[:, 1] - z))
        if gi > 0:
            assert gi == pytest.approx(d, abs=2e-6)
        else:
            assert -gi <= d + 2e-6  # inside: never more than the distance to the outline
    on = profile(shape, 2001)[::37]
    assert np.abs(shape.sdf(on[:, 0], on[:, 1], ops=NUMPY)).max() < 1e-12


@pytest.mark.parametrize("shape", SHAPES, ids=repr)
def test_unit_gradient_outside(shape):
    rng = np.random.default_rng(4)
    r, z = rng.uniform(0, 0.12, 300), rng.uniform(-0.05, 0.3, 300)
    h = 1e-7
    g = shape.sdf(r, z, ops=NUMPY)
    gr = (shape.sdf(r + h, z, ops=NUMPY) - shape.sdf(r - h, z, ops=NUMPY)) / (2 * h)
    gz = (shape.sdf(r, z + h, ops=NUMPY) - shape.sdf(r, z - h, ops=NUMPY)) / (2 * h)
    out = (g > 1e-5) & (r > 1e-6)
    assert np.allclose(np.hypot(gr, gz)[out], 1.0, atol=1e-5)


def test_rounded_cone_geometry():
    c = RoundedCone(0.02, 0.1, 0.6)
    th = c.half_angle
    # the flank through the base rim is tangent to the tip sphere: distance from the centre (0, R) equals R
    base = np.array([0.1, 0.6])
    direction = np.array([math.sin(th), math.cos(th)])
    rel = np.array([0.0, 0.02]) - base
    assert abs(rel[0] * direction[1] - rel[1] * direction[0]) == pytest.approx(0.02, rel=1e-12)
    assert c.sdf(np.array([0.1]), np.array([0.6]), ops=NUMPY)[0] == pytest.approx(0.0, abs=1e-12)
    # contact radius: sphere at small depth, flank beyond
    assert c.contact_radius_at(0.002) == pytest.approx(math.sqrt(2 * 0.02 * 0.002 - 0.002**2))
    f = Frustum(0.02, 0.1, 0.6)
    assert f.contact_radius_at(0.6) == pytest.approx(0.1)
