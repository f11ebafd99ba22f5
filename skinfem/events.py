"""Puncture events read off a run's history: what a microneedle designer asks of a run.

- ``peak_force``: the largest needle force (N) and where it happened (in a dynamic run this can be a transient
  of the snap-through, reported as such);
- ``insertion_force``: the largest force up to the epidermis puncture (the force a designer must supply); where
  that row is inside a dynamic transient (the skin's kinetic energy above TRANSIENT of its elastic energy: a snap's
  ringing, whose size follows the step that crossed the snap), its note says so and ``balanced_insertion_force``
  is the largest force at a balanced row before the puncture;
- ``epidermis_puncture``: the first step at which the crack runs from the surface through the top layer
  (``crack_through_mm``: past the onset of softening, or held open by the needle, on the needle's path), with
  the force at that step and the peak force before it (the insertion force);
- ``first_force_drop``: the first step whose force is >= 10 % below the largest force so far;
- ``dermis_entry``: the first step with the epidermis punctured and the tip in the dermis — the layer named
  ``dermis`` if the skin has one (a skin with a stratum corneum and a viable epidermis above it), else the layer
  below the top one — by the material just below it on the axis in the current configuration (the epidermis
  carried down ahead of the tip delays it);
- ``deepest``: the deepest tip position reached (and its layer).
- ``<layer>_cut_through`` (with the layers given): the first step at which the crack (or hole) on the path, from
  the surface down without a gap, reaches that layer's bottom in the undeformed configuration;
- ``tip_in_<layer>`` (with the layers given, below the top one): the first step with the needle tip in that layer,
  by the material just below it on the axis in the current configuration;
- ``backing_contact`` (a needle on a patch backing): the first step at which the skin's top touches the backing
  (``backing_force_N`` > 0): the needle is in to its base, what ends a real insertion;
- ``crack_at_cohesive_edge`` (3D): the first step whose damage reaches (within an element) the edge of the
  cohesive region, which from then on confines the crack sideways (the results then depend on ``cohesive.radius_mm``).

Each event is (name, time_s, needle_travel_mm, needle_depth_mm, reaction_force_N, note); missing events are not
reported (a run that did not puncture says so by omission, and ``summary`` says it in words).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

DROP = 0.10  # relative force drop that counts as a puncture signature
#: A row whose skin's kinetic energy is above this fraction of its elastic energy is inside a dynamic transient (-):
#: the deep demo's rows at a balanced state hold about 1e-9, those ringing in an erosion's snap 1e-2.
TRANSIENT = 1e-3


@dataclass(frozen=True)
class Event:
    name: str
    time_s: float
    needle_travel_mm: float
    needle_depth_mm: float
    reaction_force_N: float
    note: str = ""


def _event(name: str, row: dict, note: str = "") -> Event:
    return Event(name, row["time_s"], row["needle_travel_mm"], row["needle_depth_mm"], row["reaction_force_N"], note)


def detect(rows: list[dict], top_thickness_mm: float, edge_mm: float | None = None,
           top_layer: str | None = None, layers: list[tuple[str, float]] | None = None) -> list[Event]:
    """Events of a history (rows as written to history.csv); ``top_thickness_mm``: the epidermis thickness;
    ``edge_mm``: distance from the axis at which a 3D crack counts as at its cohesive region's edge (None: none);
    ``top_layer``: the top layer's name, for the dermis entry by the tip's layer in the current configuration
    (None: by the tip's depth below the undeformed surface); ``layers``: (name, depth of its bottom in mm) from
    the top down, for each layer's cut-through and tip entry."""
    if not rows:
        return []
    events = []
    peak = max(rows, key=lambda r: r["reaction_force_N"])
    events.append(_event("peak_force", peak))
    fmax = 0.0
    for r in rows:
        if fmax > 0 and r["reaction_force_N"] <= (1.0 - DROP) * fmax:
            events.append(_event("first_force_drop", r, f"{100 * (1 - r['reaction_force_N'] / fmax):.0f} % below "
                                                        f"the peak so far {fmax:.4g} N"))
            break
        fmax = max(fmax, r["reaction_force_N"])
    through = next((i for i, r in enumerate(rows) if r.get("crack_through_mm", 0.0) >= top_thickness_mm - 1e-9), None)
    if through is not None:
        before = max(rows[: through + 1], key=lambda r: r["reaction_force_N"])
        note, balanced = _transient(before, rows[: through + 1])
        events.append(_event("insertion_force", before, note))
        if balanced is not None:
            events.append(_event("balanced_insertion_force", balanced, "the largest force at a balanced row before "
                                                                       "the puncture"))
        events.append(_event("epidermis_puncture", rows[through]))
        names = [name for name, _ in layers or []]
        if "dermis" in names[1:] and "tip_layer" in rows[0]:
            entry = next((r for r in rows[through:] if r["tip_layer"] in names[names.index("dermis"):]), None)
        elif top_layer is not None and "tip_layer" in rows[0]:
            entry = next((r for r in rows[through:] if r["tip_layer"] not in (top_layer, "above")), None)
        else:
            entry = next((r for r in rows[through:] if r["needle_depth_mm"] > top_thickness_mm), None)
        if entry is not None:
            events.append(_event("dermis_entry", entry))
    for i, (name, bottom) in enumerate(layers or []):
        cut = next((r for r in rows if r.get("crack_through_mm", 0.0) >= bottom - 1e-9), None)
        if cut is not None:
            events.append(_event(f"{name}_cut_through", cut, f"the cut on the path reached {bottom * 1e3:.4g} um "
                                                             "below the undeformed surface"))
        if i > 0 and "tip_layer" in rows[0]:
            entry = next((r for r in rows if r["tip_layer"] == name), None)
            if entry is not None:
                events.append(_event(f"tip_in_{name}", entry))
    if edge_mm is not None:
        edge = next((r for r in rows if r.get("crack_damaged_radius_mm", 0.0) >= edge_mm), None)
        if edge is not None:
            events.append(_event("crack_at_cohesive_edge", edge, f"damage reached r = "
                                 f"{edge['crack_damaged_radius_mm'] * 1e3:.4g} um, within an element of the cohesive "
                                 "region's edge: the crack is confined there (cohesive.radius_mm)"))
    touch = next((r for r in rows if r.get("backing_force_N", 0.0) > 0.0), None)
    if touch is not None:
        events.append(_event("backing_contact", touch, f"the skin's top met the backing, "
                                                       f"{touch['backing_force_N'] * 1e3:.4g} mN on it"))
    deepest = max(rows, key=lambda r: r["needle_depth_mm"])
    events.append(_event("deepest", deepest, f"tip in the {deepest.get('tip_layer', '?')}"))
    return events


def _kinetic_share(row: dict) -> float:
    """The skin's kinetic energy over its elastic energy in a row (-; 0 where either is not recorded)."""
    kinetic, elastic = row.get("kinetic_energy_mJ", 0.0), row.get("elastic_energy_mJ", 0.0)
    return kinetic / elastic if elastic > 0.0 and kinetic > 0.0 else 0.0


def _transient(row: dict, rows: list[dict]) -> tuple[str, dict | None]:
    """('', None) for a row at a balanced state; else what the insertion force's row is, and the row of the largest
    force at a balanced state among ``rows`` (None if none is)."""
    share = _kinetic_share(row)
    if not share > TRANSIENT:
        return "", None
    note = f"inside a dynamic transient (kinetic energy {100 * share:.2g} % of the elastic)"
    balanced = [r for r in rows if not _kinetic_share(r) > TRANSIENT]
    if not balanced:
        return note, None
    b = max(balanced, key=lambda r: r["reaction_force_N"])
    return note + (f"; the largest at a balanced state before the puncture {b['reaction_force_N']:.4g} N at travel "
                   f"{1e3 * b['needle_travel_mm']:.1f} um"), b


def force_at_depth(rows: list[dict], depth: float):
    """The needle force (N) of a history at tip depth ``depth`` (mm), interpolated on its loading branch (from 0 at
    the surface to the first row at that depth); '' if the run did not get there."""
    import numpy as np

    if not rows or rows[-1]["needle_depth_mm"] < depth - 1e-12:
        return ""
    d = np.array([0.0] + [r["needle_depth_mm"] for r in rows])
    f = np.array([0.0] + [r["reaction_force_N"] for r in rows])
    k = int(np.argmax(d >= depth - 1e-12))
    return float(np.interp(depth, d[: k + 1], f[: k + 1]))


def write(events: list[Event], path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["event", "time_s", "needle_travel_mm", "needle_depth_mm", "reaction_force_N", "note"])
        for e in events:
            w.writerow([e.name, f"{e.time_s:.9g}", f"{e.needle_travel_mm:.9g}", f"{e.needle_depth_mm:.9g}",
                        f"{e.reaction_force_N:.9g}", e.note])


def summary(events: list[Event], top: str = "epidermis") -> str:
    """The events as log lines; ``top`` names the top layer (the one a puncture holes)."""
    names = {e.name for e in events}
    lines = [f"  {e.name:20s} t = {e.time_s:.5g} s, tip depth {e.needle_depth_mm * 1e3:.1f} um, "
             f"force {e.reaction_force_N * 1e3:.4g} mN{'; ' + e.note if e.note else ''}" for e in events]
    if "epidermis_puncture" not in names:
        lines.append(f"  the top layer ({top}) was not punctured in this run")
    return "\n".join(lines)
