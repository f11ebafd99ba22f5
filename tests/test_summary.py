"""The run summary and the needle's safety margins against hand calculations: Euler's closed forms for a uniform
column (the textbook case), a nearly uniform needle in a run, the compressive failure load sigma pi a^2."""

from __future__ import annotations

import math
import re

import pytest

import skinfem
from skinfem.buckling import MATERIALS, critical_load

E, R, L = 200e3, 0.05, 0.6  # MPa, mm, mm
I = math.pi * R**4 / 4


@pytest.mark.parametrize("n", [10, 40, 200])
def test_uniform_column_is_euler(n):
    """Clamped base: free tip pi^2 E I / (4 L^2), pinned tip (4.4934 / L)^2 E I (Timoshenko & Gere, ch. 2)."""
    assert critical_load(lambda z: R, L, E, "free", n) == pytest.approx(math.pi**2 * E * I / (4 * L**2), rel=1e-6)
    assert critical_load(lambda z: R, L, E, "pinned", n) == pytest.approx(4.493409458**2 * E * I / L**2, rel=1e-4)


def test_taper_lowers_the_load_between_its_end_sections():
    taper = critical_load(lambda z: 0.02 + 0.08 * z / L, L, E, "free")
    assert critical_load(lambda z: 0.02, L, E, "free") < taper < critical_load(lambda z: 0.1, L, E, "free")


def _number(text: str, pattern: str) -> float:
    return float(re.search(pattern, text).group(1))


def test_summary_of_a_run_against_hand_calculations(tmp_path):
    """A nearly uniform steel frustum (tip radius 20 um, base 20.1 um) pressed 10 um into the paper's skin: the
    summary's loads and margins are Euler's and sigma pi a^2 over the largest force of history.csv."""
    a, b = 0.02, 0.0201
    scene = skinfem.load(None, needle={"shape": "frustum", "tip_radius_mm": a, "base_radius_mm": b,
                                       "material": "stainless-steel"},
                         motion={"final_depth_mm": 0.01}, output={"render": False, "plots": False, "xdmf": False})
    result = skinfem.simulate(scene, tmp_path / "run", log=lambda m: None)
    text = (tmp_path / "run" / "summary.md").read_text()
    force = max(result.history["reaction_force_N"])
    steel = MATERIALS["stainless-steel"]
    r_mean = 0.5 * (a + b)
    euler = math.pi**2 * steel.youngs_modulus_GPa * 1e3 * math.pi * r_mean**4 / 4 / (4 * L**2)
    row = re.search(r"\| \*\*stainless-steel\*\* \| ([^|]+) \| ([^|]+) \| ([^|]+) \| ([^|]+) \| ([^|]+) \|", text)
    free, pinned, failure, m_buckle, m_fail = (float(g) for g in row.groups())
    assert free == pytest.approx(euler, rel=0.01)
    assert pinned == pytest.approx(4.493409458**2 / (math.pi**2 / 4) * euler, rel=0.01)
    assert failure == pytest.approx(steel.compressive_strength_MPa * math.pi * a * a, rel=1e-3)
    assert m_buckle == pytest.approx(free / force, rel=1e-2) and m_fail == pytest.approx(failure / force, rel=1e-2)
    assert _number(text, r"Largest needle force ([0-9.e+-]+) mN") == pytest.approx(1e3 * force, rel=1e-3)
    assert "The top layer (epidermis) was not holed through" in text


def test_plane_strain_summary_states_why_no_margins(tmp_path):
    scene = skinfem.load(None, skin={"model": "plane-strain"}, motion={"final_depth_mm": 0.004},
                         output={"render": False, "plots": False, "xdmf": False})
    skinfem.simulate(scene, tmp_path / "ps", log=lambda m: None)
    text = (tmp_path / "ps" / "summary.md").read_text()
    assert "per mm of blade" in text and "not evaluated in plane strain" in text


def test_summary_gives_the_surface_dimple_at_puncture():
    """The puncture line names the travel of the epidermis puncture and the surface dimple of that very row."""
    from skinfem import events
    from skinfem.summary import log_block, markdown, summarise

    scene = skinfem.load(None, motion={"final_depth_mm": 0.05})

    def row(t, cut, dimple, force):
        r = dict(time_s=t, needle_travel_mm=t, needle_depth_mm=t, reaction_force_N=force, crack_through_mm=cut,
                 surface_dimple_mm=dimple, tip_layer="epidermis")
        r.update({f"max_von_mises_MPa_{layer.name}": 1.0 for layer in scene.skin.layers})
        return r
    top = scene.skin.layers[0].thickness_mm
    rows = [row(0.01, 0.0, 0.004, 1e-3), row(0.02, 0.0, 0.009, 2e-3), row(0.03, top, 0.0123, 1e-3),
            row(0.04, top, 0.011, 1.5e-3)]
    found = events.detect(rows, top)
    s = summarise(scene, rows, found, 1.0, 100, 10, "energy: fine")
    assert s["puncture_travel_mm"] == 0.03 and s["puncture_dimple_mm"] == 0.0123
    assert "30.0 um of travel, the surface round the needle 12.3 um down then" in markdown(s)
    assert "Ended before its end time" not in markdown(s) and "Folded cells" not in markdown(s)
    for r, n in zip(rows, (0, 2, 5, 0)):
        r["folded_cells"] = n
    folded = markdown(summarise(scene, rows, found, 1.0, 100, 10, "energy: fine"))
    assert "Folded cells (" in folded and "in 2 of 4 steps from 20.0 um of travel, at most 5 at once" in folded
    ended = summarise(scene, rows, found, 1.0, 100, 10, "energy: fine", "the needle rebounded clear of the skin")
    assert "**Ended before its end time**: the needle rebounded clear of the skin." in markdown(ended)
    assert "ended before its end time: the needle rebounded" in log_block(ended)


def test_a_breakthrough_inside_a_snaps_transient_says_so_with_the_balanced_one():
    """The largest force before the puncture may be a row ringing in a snap (the skin's kinetic energy a few per cent
    of its elastic energy): the breakthrough keeps it, and its note, in events.csv, the summary and the log, names
    the transient and gives the largest force at a balanced row before the puncture; a balanced peak has no note."""
    from skinfem import events
    from skinfem.summary import log_block, markdown, summarise

    scene = skinfem.load(None, motion={"final_depth_mm": 0.05})
    top = scene.skin.layers[0].thickness_mm

    def row(t, cut, force, kinetic):
        r = dict(time_s=t, needle_travel_mm=t, needle_depth_mm=t, reaction_force_N=force, crack_through_mm=cut,
                 tip_layer="epidermis", elastic_energy_mJ=1e-4, kinetic_energy_mJ=kinetic)
        r.update({f"max_von_mises_MPa_{layer.name}": 1.0 for layer in scene.skin.layers})
        return r
    rows = [row(0.01, 0.0, 2e-3, 1e-13), row(0.02, 0.0, 5.5e-3, 1e-13), row(0.0201, 0.0, 6.1e-3, 5e-6),
            row(0.03, top, 3e-3, 1e-12)]
    found = {e.name: e for e in events.detect(rows, top)}
    e = found["insertion_force"]
    assert e.reaction_force_N == 6.1e-3 and "inside a dynamic transient (kinetic energy 5 % of the elastic)" in e.note
    assert "the largest at a balanced state before the puncture 0.0055 N at travel 20.0 um" in e.note
    b = found["balanced_insertion_force"]
    assert (b.reaction_force_N, b.needle_travel_mm) == (5.5e-3, 0.02)
    s = summarise(scene, rows, list(found.values()), 1.0, 100, 10, "energy: fine")
    assert e.note in markdown(s) and e.note in log_block(s)
    rows[2]["kinetic_energy_mJ"] = 1e-9  # the same peak at a balanced state
    again = {e.name: e for e in events.detect(rows, top)}
    assert not again["insertion_force"].note and "balanced_insertion_force" not in again


def test_the_margins_leave_out_what_the_backing_carries():
    """Once the skin is on the patch's backing, the backing takes part of the needle force off the shaft: the
    margins are over the largest force on the needle itself (10 mN with 8 on the backing is 2 on the shaft)."""
    from skinfem import events
    from skinfem.buckling import MATERIALS, margins
    from skinfem.needle import make_needle
    from skinfem.summary import summarise

    scene = skinfem.load(None, needle={"backing_radius_mm": 0.2}, motion={"final_depth_mm": 0.05})

    def row(t, force, backing):
        r = dict(time_s=t, needle_travel_mm=t, needle_depth_mm=t, reaction_force_N=force, backing_force_N=backing,
                 crack_through_mm=0.0, tip_layer="epidermis")
        r.update({f"max_von_mises_MPa_{layer.name}": 1.0 for layer in scene.skin.layers})
        return r
    rows = [row(0.01, 4e-3, 0.0), row(0.02, 10e-3, 8e-3)]
    s = summarise(scene, rows, events.detect(rows, scene.skin.layers[0].thickness_mm), 1.0, 100, 10, "energy: fine")
    shape = make_needle(scene.needle)
    for got, (name, material) in zip(s["margins"], MATERIALS.items()):
        assert got.buckling_margin == margins(shape, material, 4e-3, name).buckling_margin
    assert s["largest_force_N"] == 10e-3
