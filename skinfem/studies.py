"""Studies: families of runs with the reference paper's numbers beside ours, one command each.

``skinfem study NAME SCENE --out DIR`` runs the scene with each variant of the study and writes
``NAME.csv`` (one row per variant: ours and, where it has one, the paper's value), ``NAME.md`` (the same as a
markdown table) and the variants' run folders. A variant that stops early is reported with the depth it reached
and the reason, never dropped.

- ``tip-radius``: the paper's Table 4 (tip radius 5, 10, 20, 22 um at base radius 100 um; max reaction force and
  max skin stress);
- ``tip-shape``: rounded cone against flat-tipped frustum at each Table 4 radius (the paper's "tip radius" is
  ambiguous);
- ``depth-time``: one run, tip depth and crack extent against time (the paper's Fig. 5: epidermis passed at
  about 0.5 s, dermis bottom at about 2.5 s at 0.36 mm/s).
"""

from __future__ import annotations

import csv
from pathlib import Path

from .scene import load_scene

TABLE4 = {5: (0.06, 75.0), 10: (0.27, 74.0), 20: (1.22, 73.3), 22: (1.77, 73.3)}  # um: (N, MPa), paper Table 4


def _summarise(label: str, scene, result, error: str = "") -> dict:
    rows = result.rows
    ev = {e.name: e for e in result.events}
    vm = [max(r[k] for r in rows) for k in rows[0] if k.startswith("max_von_mises")] if rows else []
    peak, punct, ins = ev.get("peak_force"), ev.get("epidermis_puncture"), ev.get("insertion_force")
    deepest = ev.get("deepest")
    return dict(variant=label, model=scene.skin.model, force_unit="N/mm" if scene.skin.model == "plane-strain" else "N",
                peak_force=peak.reaction_force_N if peak else "", peak_depth_mm=peak.needle_depth_mm if peak else "",
                puncture_depth_mm=punct.needle_depth_mm if punct else "", puncture_time_s=punct.time_s if punct else "",
                insertion_force=ins.reaction_force_N if ins else "",
                insertion_depth_mm=ins.needle_depth_mm if ins else "",
                deepest_mm=deepest.needle_depth_mm if deepest else "", max_von_mises_MPa=max(vm) if vm else "",
                dofs=result.dofs, steps=result.steps, newton=result.newton, cutbacks=result.cutbacks,
                wall_s=result.wall, status=error or "completed")


def _run_variants(name: str, variants: list[tuple[str, list[str], dict]], scene_path, overrides, out: Path):
    """Run each (label, overrides, paper values) variant; write the table as it grows. Returns (table, results)."""
    from .run import RunError, run

    out.mkdir(parents=True, exist_ok=True)
    table, results = [], []
    for label, extra, paper in variants:
        scene = load_scene(scene_path, list(overrides) + extra)
        error = ""
        try:
            result = run(scene, out / label)
        except RunError as err:
            print(f"skinfem study {name}: {label}: {err}", flush=True)
            error = str(err).split(":")[0]
            result = err.result
        row = _summarise(label, scene, result, error)
        row.update(paper)
        table.append(row)
        results.append(result)
        _write(name, table, out)
    return table, results


def _write(name: str, table: list[dict], out: Path) -> None:
    keys = list(dict.fromkeys(k for row in table for k in row))
    with open(out / f"{name}.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(table)

    def fmt(v):
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(row.get(k, "")) for k in keys) + " |" for row in table]
    (out / f"{name}.md").write_text("\n".join(lines) + "\n")


def tip_radius(scene_path, overrides, out: Path, shapes: tuple[str, ...] | None = None) -> list[dict]:
    """Table 4's tip radii with the scene's needle shape, or with each of ``shapes``."""
    variants = []
    for shape in shapes or (load_scene(scene_path, overrides).needle.shape,):
        for r_um, (force, stress) in TABLE4.items():
            extra = [f"needle.tip_radius_mm={r_um * 1e-3}"] + ([f"needle.shape={shape}"] if shapes else [])
            variants.append((f"{shape}-{r_um}um", extra, dict(paper_max_force_N=force, paper_max_stress_MPa=stress)))
    return _run_variants("tip_shape" if shapes else "tip_radius", variants, scene_path, overrides, out)[0]


def depth_time(scene_path, overrides, out: Path) -> list[dict]:
    """One run; also ``depth_time.png``: tip depth and crack extent against time, the paper's Fig. 5 times marked."""
    from .output import depth_time_plot

    paper = dict(paper_epidermis_passed_s=0.5, paper_dermis_bottom_s=2.5)
    table, (result,) = _run_variants("depth_time", [("run", [], paper)], scene_path, overrides, out)
    scene = load_scene(scene_path, overrides)
    if result.rows:
        depth_time_plot(result.rows, out / "depth_time.png", scene.title, scene.skin.layers[0].thickness_mm,
                        {"paper: epidermis passed": 0.5, "paper: dermis bottom": 2.5})
    return table


STUDIES = {
    "tip-radius": tip_radius,
    "tip-shape": lambda s, o, out: tip_radius(s, o, out, shapes=("rounded-cone", "frustum")),
    "depth-time": depth_time,
}
