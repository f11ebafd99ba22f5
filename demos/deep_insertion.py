# %% [markdown]
# # A needle to its base: deep insertion into forearm skin
#
# The paper's needle (a 20 um tip, 100 um base radius, 600 um long) at 0.36 mm/s, standing on a patch backing,
# into the skin library's forearm skin: a stiff stratum corneum and viable epidermis over a strongly stiffening
# dermis (Ogden alpha = 15, fitted to Ni Annaidh 2012's large-strain data) and a hypodermis. The needle's path
# fails as a consumed core of radius 25 um whose cells go when their strain energy density pays for the wall they
# open (toughness 10 J/m^2, Meliga 2017); friction 0.3 on the needle. The questions: how deep does the needle go,
# when does the tip reach the dermis, is the dermis cut, what force does the applicator need over the stroke, and
# how much of it is friction?
#
# Units: mm, N, MPa, s. The full run takes about half an hour on one core (36 min measured beside three to five
# other runs, 2026-12-25; its numbers in `docs/findings/deep.md`): the skin meets the backing at about 635 um of
# travel. With `mesh={"size_path_mm": 0.016}` below, about 4 minutes, the backing within 0.4 %. A run that stops
# early says where and why, and what it measured is read below all the same. `SKINFEM_QUICK=1`: the first 30 um, a
# check of the pipeline in seconds.

# %%
import os
from pathlib import Path

import numpy as np
from mpi4py import MPI

import skinfem

show = print if MPI.COMM_WORLD.rank == 0 else (lambda *args, **kw: None)
here = Path(__file__).resolve().parent
out = Path(os.environ.get("SKINFEM_DEMO_OUT", here / "output" / "deep_insertion"))
quick = bool(os.environ.get("SKINFEM_QUICK"))

# %% [markdown]
# ## The scene
# `demos/deep_insertion.toml` says why each value is what it is. The travel asked (680 um) is past the needle's
# length: the backing, a rigid disk of 0.4 mm radius through the needle's base, meets the skin first.

# %%
scene = skinfem.load(here / "deep_insertion.toml", motion={"final_depth_mm": 0.03} if quick else {})
show([(layer.name, layer.thickness_mm) for layer in scene.skin.layers])

# %% [markdown]
# ## Run
# Every eroded row of the core is a snap that the damped dynamics crosses (the scene's stiffness-proportional
# damping overdamps the snap's fast ringing at the cells beside the needle); the run checkpoints every two minutes
# (`skinfem run demos/deep_insertion.toml --out DIR --resume` continues a stopped one).

# %%
from skinfem.simulation import RunError  # noqa: E402

try:
    result = skinfem.simulate(scene, out, overwrite=True)
except RunError as stopped:  # it says where and why; the history up to there is the measurement
    show(stopped)
    result = stopped.result

# %% [markdown]
# ## What the skin did
# The events in order, then the stroke every 100 um: the force, its friction and backing parts, the hole on the
# axis (the cut) and where the tip is.

# %%
for e in result.events:
    show(f"{e.name:26s} travel {e.needle_travel_mm * 1e3:6.1f} um  force {e.reaction_force_N * 1e3:7.3f} mN")
h = result.history
show(" travel  force  friction  backing   hole  tip below surface  layer")
for travel in np.arange(0.1, h["needle_travel_mm"][-1] + 1e-9, 0.1):
    i = int(np.argmin(abs(h["needle_travel_mm"] - travel)))
    show(f"{h['needle_travel_mm'][i] * 1e3:6.0f} {h['reaction_force_N'][i] * 1e3:7.2f} "
         f"{h['friction_force_N'][i] * 1e3:8.2f} {h['backing_force_N'][i] * 1e3:8.2f} "
         f"{h['crack_through_mm'][i] * 1e3:7.0f} {h['tip_below_deformed_surface_mm'][i] * 1e3:10.0f}       "
         f"{h['tip_layer'][i]}")

# %% [markdown]
# ## The stroke
# The needle force with its friction and backing parts against travel, and the hole's depth beside the travel.

# %%
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

if MPI.COMM_WORLD.rank == 0:
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    travel = h["needle_travel_mm"] * 1e3
    for key, label in (("reaction_force_N", "needle force"), ("friction_force_N", "friction part"),
                       ("backing_force_N", "backing part")):
        ax.plot(travel, h[key] * 1e3, label=label)
    ax.set_xlabel("needle travel (um)")
    ax.set_ylabel("force (mN)")
    ax.legend()
    bx.plot(travel, h["crack_through_mm"] * 1e3, label="hole on the axis")
    bx.plot(travel, travel, "k:", label="travel")
    bx.set_xlabel("needle travel (um)")
    bx.set_ylabel("depth below the undeformed surface (um)")
    bx.legend()
    fig.tight_layout()
    fig.savefig(out / "stroke.png", dpi=120)
if (out / "summary.md").exists():
    show((out / "summary.md").read_text())
