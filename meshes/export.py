"""Write the gmsh mesh of a scene to a .msh file for inspection: export.py SCENE.toml [--set k=v ...] [-o OUT]."""

import argparse
from pathlib import Path

from skinfem.mesh import export
from skinfem.scene import load_scene

ap = argparse.ArgumentParser()
ap.add_argument("scene", nargs="?")
ap.add_argument("--set", dest="overrides", action="append", default=[])
ap.add_argument("-o", "--out")
args = ap.parse_args()
scene = load_scene(args.scene, args.overrides)
out = Path(args.out or Path(__file__).parent / f"{Path(args.scene or 'default').stem}-{scene.skin.model}.msh")
export(scene, out)
print(f"wrote {out}")
