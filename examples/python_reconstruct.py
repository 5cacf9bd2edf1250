# %% [markdown]
# # orgmesh from Python
#
# A notebook-style walk through the `orgmesh` package (cells are separated by `# %%`; run it as a
# script, or open it in Jupyter / VS Code as a notebook). Install the wheel first (README, "Python"),
# then run from the repository root:
#
#     python examples/python_reconstruct.py
#
# Everything it writes goes to `out/python-example/`.

# %%
from pathlib import Path

import numpy as np

import orgmesh

out = Path("out/python-example")
out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## 1. A scan is a matrix
#
# Row `i` is a height step, column `j` an angle step, and `r[i, j]` the distance of the surface
# from the turntable axis. Here: a five-lobed vase, 120 rows × 360 columns (one degree apart, a
# full turn), with a dropout the reconstruction has to fill.

# %%
rows, cols = 120, 360
theta = np.radians(np.arange(cols))
z = np.linspace(0.0, 1.0, rows)[:, None]
radii = 30.0 + 3.0 * np.cos(5 * theta)[None, :] + 8.0 * np.sin(np.pi * z)
radii[50:58, 100:120] = np.nan  # a void: NaN (or r <= 0) marks a sample the sensor missed

# %% [markdown]
# ## 2. Reconstruct
#
# The face connectivity comes from the grid alone, so the result is always a closed, oriented,
# manifold solid. `voids="inpaint"` fills the hole (thin-plate, in physical spacing);
# `kind` picks the faces (quad, tri, tri-alt, hex, trapezoid, rhombus, mixed).

# %%
solid = orgmesh.reconstruct(radii, z_step=0.5, kind="quad", voids="inpaint")
print(solid)
print("volume", solid.volume, "mm³; area", solid.area, "mm²; condition", solid.condition)
print("faces by corner count:", {n: f.shape for n, f in solid.faces.items()})
print("report keys:", sorted(solid.report))
# Which samples were filled: the status mask (0 valid, 1 void, 2 filled, 3 replaced).
print("filled samples:", int((solid.status == orgmesh.STATUS_CODES["filled"]).sum()))

# %% [markdown]
# The vertex array is the buffer Rust produced (no copy), read-only so that `volume` and the
# report stay true of it; copy it to edit. Vertex `k` is sample `k` (row-major).

# %%
v = solid.vertices
print(v.shape, v.dtype, "writeable:", v.flags.writeable)
i, j = 60, 45
print("sample", (i, j), "→ vertex", v[i * cols + j], "at radius", np.hypot(*v[i * cols + j, :2]))

# %% [markdown]
# ## 3. Save: every writer, picked by the extension
#
# STL/3MF hold triangles; OBJ/PLY/OFF hold triangles by default, or the organized polygons with
# `faces="polygons"`; `.step` is a faceted CAD solid; `.msh`/`.vtu` the BEM boundary mesh.

# %%
for name, kw in [("vase.stl", {}), ("vase.3mf", {}), ("vase-quads.ply", {"faces": "polygons"}), ("vase.obj", {})]:
    info = solid.save(out / name, **kw)
    print(name, "→", info["format"], info["faces"], info["written_faces"], "faces")
print(solid.save(out / "vase-bem.vtu", bem_elements=2000)["boundary_mesh"])

# %% [markdown]
# ## 4. Matrix operators before reconstructing
#
# Spike removal and edge-preserving smoothing (`filter`), located shape edits (`modify`): they
# change radii, never the face listing.

# %%
noisy = radii + np.random.default_rng(0).normal(0.0, 0.05, radii.shape)
noisy[30, 200] *= 1.8  # a spike
clean, status, steps = orgmesh.filter(noisy, ["spikes", "median:3"], z_step=0.5)
print("replaced by spike removal:", int((status == orgmesh.STATUS_CODES["replaced"]).sum()), [s["step"] for s in steps])
bumped, _, changed = orgmesh.modify(radii, "gauss:9x9:+0.15", at=(90, 180), z_step=0.5)
print("modify:", changed)
print("bumped volume", orgmesh.reconstruct(bumped, z_step=0.5).volume)

# %% [markdown]
# ## 5. The virtual scanner and real scans
#
# `scan_mesh` ray-casts a closed mesh about an axis into a scan (here our own solid, read back);
# `read_scan` reads scanner files (NPY, text, Cyberware, point clouds, depth images) as the CLI
# does, returning `(radii, meta, status)` ready for `reconstruct(radii, mask=status, **meta)`.

# %%
mesh = orgmesh.read_mesh(out / "vase.stl")
scan, meta, info = orgmesh.scan_mesh(mesh, 60, 180)
print("virtual scan", scan.shape, info["stats"])
again = orgmesh.reconstruct(scan, **{k: v for k, v in meta.items() if k != "rgb"})
print("rescanned volume", again.volume, "vs", solid.triangulated_volume)

fran = Path("fixtures/real/cyberware-fran/fran_cut")
if fran.exists():
    r, meta, status = orgmesh.read_scan(fran)
    head = orgmesh.reconstruct(r, mask=status, **meta)
    print("fran_cut:", head, head.warnings)

# %% [markdown]
# ## 6. Interop and errors
#
# `to_trimesh()` / `to_open3d()` when those packages are installed. Bad input raises
# `orgmesh.OrgmeshError` (a `ValueError`) with the library's sentence.

# %%
try:
    tm = solid.to_trimesh()
    print("trimesh:", tm.is_watertight, tm.volume)
except ImportError as e:
    print(e)
try:
    orgmesh.reconstruct(np.full((4, 8), np.nan))
except orgmesh.OrgmeshError as e:
    print("OrgmeshError:", e)
