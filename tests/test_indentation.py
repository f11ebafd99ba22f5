"""Indentation of a large homogeneous block (a stand-in for the half-space) against closed-form contact mechanics:
rigid sphere (the rounded tip at depths within its cap) vs Hertz and Sneddon, rigid flat punch (the frustum) vs
Boussinesq/Sneddon; convergence with mesh and penalty; equilibrium of needle force and support reactions."""

from __future__ import annotations

import pytest
from conftest import flat_punch_force, half_space, hertz_force, sneddon_sphere_force

from skinfem.simulation import run

R_TIP = 0.02
NEO_HOOKE = dict(mu=1.0, alpha=2.0)  # one-term Ogden with alpha = 2 is neo-Hookean


def _quiet(scene):
    return run(scene, None, log=lambda msg: None)


@pytest.fixture(scope="module")
def sphere_fine():
    s = half_space(depth=R_TIP / 5, h=0.001, **NEO_HOOKE)
    return s, _quiet(s)


def test_sphere_matches_sneddon_and_hertz(sphere_fine):
    """Within 2 % of Sneddon's exact (linear, true sphere) solution at every depth up to R/5, within 1 % at the
    first step (R/30), and within 3 % of Hertz (paraboloid) up to R/10. Hertz itself is 2 % above Sneddon at R/5."""
    s, r = sphere_fine
    layer = s.skin.layers[0]
    for row in r.rows:
        d, F = row["needle_depth_mm"], row["reaction_force_N"]
        assert F / sneddon_sphere_force(layer, R_TIP, d) == pytest.approx(1.0, abs=0.02), d
        if d <= R_TIP / 10 + 1e-12:
            assert F / hertz_force(layer, R_TIP, d) == pytest.approx(1.0, abs=0.03), d
    first = r.rows[0]
    assert first["reaction_force_N"] / sneddon_sphere_force(layer, R_TIP, first["needle_depth_mm"]) == \
        pytest.approx(1.0, abs=0.01)


def test_surface_dimple_is_hertz(sphere_fine):
    """Where the skin leaves a sphere, Hertz's surface has sunk delta/2 (a^2 = R delta), and one tenth of a contact
    radius beyond 0.43 delta: the reported dimple (the first node off the needle) lies between; the tip is the rest
    of the depth below it, in the block."""
    for row in sphere_fine[1].rows:
        d = row["needle_depth_mm"]
        if d >= R_TIP / 10 - 1e-12:
            assert 0.40 < row["surface_dimple_mm"] / d < 0.5, d
        assert row["tip_below_deformed_surface_mm"] == pytest.approx(d - row["surface_dimple_mm"], rel=1e-9)
        assert row["tip_layer"] == "bulk"


def test_needle_force_balances_support_reactions(sphere_fine):
    for row in sphere_fine[1].rows:
        assert row["support_reaction_N"] == pytest.approx(row["reaction_force_N"], rel=1e-6)
        assert row["max_penetration_mm"] < 0.01 * row["needle_depth_mm"]  # the penalty keeps contact tight


def test_sphere_force_converges_with_mesh_and_penalty(sphere_fine):
    """Halving h changes the force at R/5 by < 1 %; a 10x stiffer penalty by < 1 % (and increases it)."""
    s, fine = sphere_fine
    F_fine = fine.rows[-1]["reaction_force_N"]
    coarse = _quiet(half_space(depth=R_TIP / 5, h=0.002, **NEO_HOOKE)).rows[-1]["reaction_force_N"]
    stiff = _quiet(half_space(depth=R_TIP / 5, h=0.002, contact=dict(penalty_factor=500.0),
                              **NEO_HOOKE)).rows[-1]["reaction_force_N"]
    assert abs(coarse / F_fine - 1.0) < 0.01
    assert 0.0 <= stiff / coarse - 1.0 < 0.01


def test_flat_punch_converges_to_boussinesq():
    """Flat punch (radius a, singular edge) at d = a/20: the force approaches 2 E* a d as h is halved."""
    errors = []
    for h in (0.002, 0.001):
        s = half_space(shape="frustum", depth=R_TIP / 20, h=h, **NEO_HOOKE)
        row = _quiet(s).rows[-1]
        errors.append(row["reaction_force_N"] / flat_punch_force(s.skin.layers[0], R_TIP, row["needle_depth_mm"]) - 1)
    assert abs(errors[1]) < abs(errors[0])  # converging
    assert abs(errors[1]) < 0.02


def test_augmented_lagrangian_takes_the_penalty_out_of_the_force():
    """A soft penalty (2 x E/h) leaves the sphere's force at R/5 more than 5 % below a stiff one's (500 x E/h); the
    augmented Lagrangian with the same soft penalty, its Uzawa passes held to 1 nm, comes within 0.3 % of the stiff
    one with every node within the tolerance at every step; with its once-a-step update only (the default
    tolerance, 2 % of R, is not reached), the penetration left is that of a step's pressure increment: within 3 %,
    and at R/5 less than a third of the penalty's. The history counts the passes: one or more in every step of the
    1 nm run (a soft penalty's first solve leaves far more), none in the once-a-step run's."""
    def final(**contact):
        r = _quiet(half_space(depth=R_TIP / 5, h=0.002, contact=contact, **NEO_HOOKE))
        return r.rows[-1]["reaction_force_N"], r.rows[-1]["max_penetration_mm"], max(
            row["max_penetration_mm"] for row in r.rows), [row["contact_passes"] for row in r.rows]

    stiff, _, _, none = final(penalty_factor=500.0)
    soft, soft_pen, _, _ = final(penalty_factor=2.0)
    augmented, _, pen, passes = final(penalty_factor=2.0, enforcement="augmented-lagrangian",
                                      penetration_tolerance_mm=1e-6)
    lagged, lagged_pen, _, lagged_passes = final(penalty_factor=2.0, enforcement="augmented-lagrangian")
    assert soft / stiff - 1.0 < -0.05
    assert abs(augmented / stiff - 1.0) < 0.003
    assert pen <= 1e-6
    assert abs(lagged / stiff - 1.0) < 0.03 and abs(lagged / stiff - 1.0) < abs(soft / stiff - 1.0) / 3
    assert lagged_pen < soft_pen / 3
    assert min(passes) >= 1 and max(lagged_passes) == 0 == max(none)


def test_augmented_lagrangian_energy_audit_closes_as_the_steps_shrink():
    """Frictionless elastic indentation stores the needle's work as strain energy: the audit's residual is then the
    trapezoids' error, of second order in the step. With the augmented Lagrangian's contact counted as the work done
    into it step by step (at each step's own multipliers; where Uzawa's passes to 1 nm change them within a step, the
    potential's change less its multiplier-integral), the residual at R/5 is below 0.5 % with 12 steps and falls more
    than 3x from 6 to 12, as the pure penalty's does, and the contact, near its impenetrable limit, holds less than
    1 % of the work; the value of the last step's contact potential in its place left -2.8 % and -2.2 % (first
    order)."""
    def audit(steps, **contact):
        d = R_TIP / 5
        r = _quiet(half_space(depth=d, h=0.002, contact=dict(penalty_factor=2.0, **contact),
                              solver=dict(dt_initial_s=d / steps, dt_max_s=d / steps), **NEO_HOOKE))
        assert len(r.rows) == steps
        last = r.rows[-1]
        return last["energy_residual_mJ"] / last["external_work_mJ"], last["contact_energy_mJ"] / last[
            "external_work_mJ"]

    augmented = dict(enforcement="augmented-lagrangian")
    for contact in ({}, augmented, dict(augmented, penetration_tolerance_mm=1e-6)):
        (coarse, _), (fine, stored) = audit(6, **contact), audit(12, **contact)
        assert abs(fine) < 0.005 and abs(coarse) > 3.0 * abs(fine), contact
        if contact:
            assert abs(stored) < 0.01
