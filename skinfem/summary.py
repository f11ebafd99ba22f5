"""The run summary: the answers a microneedle designer asks of a run, in ``summary.md`` and at the end of the log.

Breakthrough force (the largest needle force before the epidermis is holed through) and its travel, the puncture
time, the depth reached and the cut, the inserted fraction of the needle, the largest stress per layer, the energy
balance, the cost, and the needle's safety margins (:mod:`skinfem.buckling`): its Euler buckling load (free and
pinned tip) and compressive failure load, each over the largest force on the needle itself (the run's needle force
less what the patch's backing carries).
"""

from __future__ import annotations

from .buckling import MATERIALS, NeedleMaterial, margins
from .needle import make_needle


def _material(needle) -> tuple[str, NeedleMaterial] | None:
    if needle.material is None and needle.youngs_modulus_GPa is None:
        return None
    own = needle.youngs_modulus_GPa is not None or needle.compressive_strength_MPa is not None
    name = (needle.material or "given") + (" (own values)" if own else "")
    if needle.material is None:  # both values given (the scene checks it)
        return name, NeedleMaterial(needle.youngs_modulus_GPa, needle.compressive_strength_MPa, "the scene's values")
    base = MATERIALS[needle.material]
    E = needle.youngs_modulus_GPa or base.youngs_modulus_GPa
    S = needle.compressive_strength_MPa or base.compressive_strength_MPa
    return name, NeedleMaterial(E, S, "the scene's values" if own else base.source)


def summarise(scene, rows: list[dict], events: list, wall_s: float, dofs: int, newton: int, energy: str,
              ended: str = "", stopped: str = "") -> dict:
    """The summary's numbers (a dict; lengths in mm, forces in N, stresses in MPa); ``ended``: why the run ended
    before its end time as it should (an impact's rebound; "" if it did not); ``stopped``: where and why a run that
    failed stopped ("" if it did not), its numbers then those of the history up to there."""
    by = {e.name: e for e in events}
    last = rows[-1]
    peak = max(rows, key=lambda r: r["reaction_force_N"])
    names = [layer.name for layer in scene.skin.layers]
    out = dict(title=scene.title, model=scene.skin.model, steps=len(rows), dofs=dofs, newton=newton, wall_s=wall_s,
               travel_mm=last["needle_travel_mm"], tip_depth_mm=last["needle_depth_mm"],
               cut_depth_mm=last.get("crack_through_mm", 0.0), largest_force_N=peak["reaction_force_N"],
               largest_force_travel_mm=peak["needle_travel_mm"], energy=energy,
               max_stress_MPa={n: max(r[f"max_von_mises_MPa_{n}"] for r in rows) for n in names}, ended=ended,
               stopped=stopped)
    folded = [r for r in rows if r.get("folded_cells", 0) > 0]
    if folded:  # steps whose mesh no longer follows the skin somewhere (skinfem.quantities.Distortion)
        out.update(folded_steps=len(folded), folded_from_mm=folded[0]["needle_travel_mm"],
                   folded_most=max(r["folded_cells"] for r in folded))
    out["inserted_fraction"] = out["cut_depth_mm"] / scene.needle.length_mm
    out["top_layer"] = names[0]
    if "insertion_force" in by:
        e = by["insertion_force"]
        out.update(breakthrough_force_N=e.reaction_force_N, breakthrough_travel_mm=e.needle_travel_mm,
                   breakthrough_note=e.note)
    if "epidermis_puncture" in by:
        e = by["epidermis_puncture"]
        out.update(puncture_time_s=e.time_s, puncture_travel_mm=e.needle_travel_mm)
        at = next((r for r in rows if r["time_s"] == e.time_s), None)
        if at is not None and "surface_dimple_mm" in at:
            out["puncture_dimple_mm"] = at["surface_dimple_mm"]
    if "backing_contact" in by:
        out.update(backing_travel_mm=by["backing_contact"].needle_travel_mm)
    out["per_mm"] = scene.skin.model == "plane-strain"
    if not out["per_mm"]:
        shape = make_needle(scene.needle)
        # the shaft carries the needle force less what the patch's backing takes
        force = max(r["reaction_force_N"] - r.get("backing_force_N", 0.0) for r in rows)
        chosen = _material(scene.needle)
        out["margins"] = [margins(shape, m, force, name) for name, m in MATERIALS.items()]
        out["chosen"] = margins(shape, chosen[1], force, chosen[0]) if chosen else None
    return out


def markdown(s: dict) -> str:
    """The summary as Markdown (summary.md)."""
    per = " per mm of blade" if s["per_mm"] else ""
    lines = [f"# {s['title']}", "", f"Model: {s['model']}, {s['dofs']} DOFs, {s['steps']} steps, {s['newton']} Newton "
             f"iterations, {s['wall_s']:.1f} s wall.", ""]
    if s.get("ended"):
        lines += [f"**Ended before its end time**: {s['ended']}.", ""]
    if s.get("stopped"):
        lines += [f"**Stopped before its end time**: {s['stopped']}. What follows is of the run up to there, "
                  "which history.csv holds.", ""]
    if "breakthrough_force_N" in s:
        lines.append(f"- **Breakthrough force {1e3 * s['breakthrough_force_N']:.4g} mN{per}** at "
                     f"{1e3 * s['breakthrough_travel_mm']:.1f} um of travel (the largest force before the epidermis "
                     f"is holed through{'; ' + s['breakthrough_note'] if s.get('breakthrough_note') else ''}).")
    else:
        lines.append(f"- The top layer ({s['top_layer']}) was not holed through in this run.")
    if "puncture_time_s" in s:
        dimple = (f", the surface round the needle {1e3 * s['puncture_dimple_mm']:.1f} um down then"
                  if "puncture_dimple_mm" in s else "")
        lines.append(f"- Epidermis punctured at t = {s['puncture_time_s']:.4g} s, {1e3 * s['puncture_travel_mm']:.1f} "
                     f"um of travel{dimple}.")
    lines += [f"- Travel {1e3 * s['travel_mm']:.1f} um; tip {1e3 * s['tip_depth_mm']:.1f} um below the undeformed "
              f"surface; cut (crack from the surface) {1e3 * s['cut_depth_mm']:.1f} um, "
              f"{100 * s['inserted_fraction']:.0f} % of the needle's length.",
              *([f"- The skin's top met the patch backing at {1e3 * s['backing_travel_mm']:.1f} um of travel (the "
                 "needle in to its base)."] if "backing_travel_mm" in s else []),
              f"- Largest needle force {1e3 * s['largest_force_N']:.4g} mN{per} at "
              f"{1e3 * s['largest_force_travel_mm']:.1f} um of travel.",
              "- Largest von Mises stress: " + ", ".join(f"{k} {v:.3g} MPa" for k, v in s["max_stress_MPa"].items())
              + ".", f"- Energy balance: {s['energy'].split(': ', 1)[-1]}.",
              *([f"- Folded cells (turned inside out between their quadrature points: the mesh no longer follows the "
                 f"skin there) in {s['folded_steps']} of {s['steps']} steps from {1e3 * s['folded_from_mm']:.1f} um "
                 f"of travel, at most {s['folded_most']} at once: the stresses and forces there are the mesh's, "
                 "not the skin's."] if "folded_steps" in s else []), ""]
    if s["per_mm"]:
        lines.append("Safety margins: not evaluated in plane strain (a blade buckles as a plate, and the forces "
                     "are per mm of blade).")
        return "\n".join(lines) + "\n"
    lines += ["## The needle's safety margins", "",
              "Euler buckling of the tapered needle clamped in its patch (tip free: before the skin holds it; tip "
              "pinned: held by the skin) and compressive failure at the tip section, each over the largest needle "
              "force of the run less what the patch's backing carries. Typical material values (`skinfem.buckling`); "
              "give the needle's own with "
              "`needle.youngs_modulus_GPa` and `needle.compressive_strength_MPa`.", "",
              "| material | buckling, free tip (N) | buckling, pinned tip (N) | compressive failure (N) | "
              "buckling margin | failure margin |", "|---|---|---|---|---|---|"]
    chosen = s["chosen"]
    rows = ([chosen] if chosen else []) + [m for m in s["margins"] if not chosen or m.material != chosen.material]
    for m in rows:
        lines.append(f"| {'**' + m.material + '**' if m is chosen else m.material} | {m.buckling_free_N:.4g} | "
                     f"{m.buckling_pinned_N:.4g} | {m.failure_N:.4g} | {m.buckling_margin:.3g} | "
                     f"{m.failure_margin:.3g} |")
    return "\n".join(lines) + "\n"


def log_block(s: dict) -> str:
    """A few lines for the end of the log."""
    per = " per mm" if s["per_mm"] else ""
    note = f" ({s['breakthrough_note']})" if s.get("breakthrough_note") else ""
    head = (f"breakthrough force {1e3 * s['breakthrough_force_N']:.4g} mN{per} at travel "
            f"{1e3 * s['breakthrough_travel_mm']:.1f} um{note}" if "breakthrough_force_N" in s
            else f"the top layer ({s['top_layer']}) was not holed through")
    lines = [f"skinfem: summary: {head}; cut depth {1e3 * s['cut_depth_mm']:.1f} um; tip "
             f"{1e3 * s['tip_depth_mm']:.1f} um below the undeformed surface; largest force "
             f"{1e3 * s['largest_force_N']:.4g} mN{per}"]
    if s.get("ended"):
        lines.append(f"skinfem: ended before its end time: {s['ended']}")
    if not s["per_mm"]:
        m = s["chosen"] or min(s["margins"], key=lambda x: x.buckling_margin)
        which = "" if s["chosen"] else " (the weakest library material)"
        lines.append(f"skinfem: needle {m.material}{which}: buckling margin {m.buckling_margin:.3g}, compressive "
                     f"failure margin {m.failure_margin:.3g} (summary.md)")
    return "\n".join(lines)
