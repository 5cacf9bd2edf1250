#!/usr/bin/env python3
"""check_3mf.py DIR -- read every FILE.3mf in DIR with two independent 3MF readers and compare
what they read with FILE.report.json (and FILE.expect.json, written by verify/run-matrix).

  * lib3mf (the 3MF Consortium's reference implementation, PyPI `lib3mf`): the package opens
    without warnings; the model unit is the scan's units; one mesh object and one build item;
    the triangle count is the report's `triangles` and the vertex count that of a closed
    triangle mesh using every vertex, euler + triangles / 2 (the report's `vertices`, plus
    the centre samples the triangulation fans hexagons around in the hex kinds); lib3mf's own
    manifold-and-oriented test passes; the signed volume of its float32 vertices equals the
    report's `triangulated_volume` within VOL_TOL_F32; a scan with RGB (its sidecar names
    `rgb`) gives every triangle colour-group properties, and a scan without gives none.
  * trimesh's 3MF loader (lxml, networkx): one geometry with the same counts, every vertex
    used, watertight and winding-consistent, and the volume of its double-precision vertices
    within VOL_TOL_F64.
Run with the verify venv python (needs lib3mf, trimesh, lxml, networkx, numpy).
"""

import json
import os
import sys
import warnings

import numpy as np

# lib3mf keeps coordinates as float32 (as STL does): the volume moves by up to 6.1e-8 relative
# on the run-matrix rows (measured); check_mesh.py's STL tolerance. trimesh parses the decimal
# text into doubles, which the writer made round-trip exactly: only the summation order
# differs (at most 9.7e-16 measured).
VOL_TOL_F32 = 1e-5
VOL_TOL_F64 = 1e-9

# lib3mf's eModelUnit values against orgmesh's unit symbols (src/io/threemf.rs, Unit::symbol).
LIB3MF_UNITS = {"um": 0, "mm": 1, "cm": 2, "in": 3, "ft": 4, "m": 5}
UNIT_ALIASES = {"µm": "um", "micron": "um", "millimeter": "mm", "millimetre": "mm", "centimeter": "cm",
                "inch": "in", "foot": "ft", "meter": "m", "metre": "m"}


def rel_close(a, b, tol):
    return abs(a - b) <= tol * max(abs(a), abs(b), 1e-300)


def signed_volume(verts, tris):
    v = np.asarray(verts, dtype=np.float64)
    t = np.asarray(tris, dtype=np.int64)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def expected_vertices(report):
    """Vertices of the file: a closed triangle mesh whose every vertex is used has
    V = euler + E - F = euler + T / 2 (E = 3T / 2)."""
    e, t = report.get("euler"), report.get("triangles")
    return e + t // 2 if isinstance(e, int) and isinstance(t, int) else None


def scan_has_rgb(expect):
    """Whether the fixture scan has colour: its sidecar names an `rgb` file."""
    scan = expect.get("scan", "") if isinstance(expect, dict) else ""
    side = os.path.splitext(scan)[0] + ".json"
    try:
        with open(side) as fh:
            return "rgb" in json.load(fh)
    except (OSError, ValueError):
        return False


def check_lib3mf(path, report, want_rgb):
    import lib3mf
    reasons = []
    wrapper = lib3mf.get_wrapper()
    model = wrapper.CreateModel()
    reader = model.QueryReader("3mf")
    try:
        reader.ReadFromFile(path)
    except Exception as e:  # lib3mf raises ELib3MFException
        return ["lib3mf: cannot read: %s" % e], None
    if reader.GetWarningCount():
        reasons.append("lib3mf: %d reader warnings, first: %s" % (reader.GetWarningCount(), reader.GetWarning(0)))
    units = str(report.get("units", "mm")).strip().lower()
    units = UNIT_ALIASES.get(units, units)
    if LIB3MF_UNITS.get(units) != int(model.GetUnit()):
        reasons.append("lib3mf: unit %s, the scan's units are %r" % (model.GetUnit(), report.get("units")))
    meshes = []
    it = model.GetMeshObjects()
    while it.MoveNext():
        meshes.append(it.GetCurrentMeshObject())
    items = model.GetBuildItems()
    n_items = 0
    while items.MoveNext():
        n_items += 1
    if len(meshes) != 1 or n_items != 1:
        reasons.append("lib3mf: %d mesh objects and %d build items, expected one of each" % (len(meshes), n_items))
    if not meshes:
        return reasons, None
    o = meshes[0]
    nv, nt = o.GetVertexCount(), o.GetTriangleCount()
    if nv != expected_vertices(report):
        reasons.append("lib3mf: %d vertices, euler + triangles / 2 = %s" % (nv, expected_vertices(report)))
    if nt != report.get("triangles"):
        reasons.append("lib3mf: %d triangles, report %s" % (nt, report.get("triangles")))
    if not o.IsManifoldAndOriented():
        reasons.append("lib3mf: not manifold and oriented")
    verts = [v.Coordinates[0:3] for v in o.GetVertices()]
    tris = [t.Indices[0:3] for t in o.GetTriangleIndices()]
    vol = signed_volume(verts, tris) if tris else 0.0
    want = report.get("triangulated_volume")
    if not isinstance(want, (int, float)) or not rel_close(vol, want, VOL_TOL_F32):
        reasons.append("lib3mf: volume %.12g, report triangulated_volume %s (tol %g)" % (vol, want, VOL_TOL_F32))
    groups = {}
    cg = model.GetColorGroups()
    while cg.MoveNext():
        g = cg.GetCurrentColorGroup()
        groups[g.GetResourceID()] = g.GetCount()
    if want_rgb:
        props = o.GetAllTriangleProperties()
        uncoloured = sum(1 for p in props if p.ResourceID not in groups)
        if not groups or uncoloured or len(props) != nt:
            reasons.append("lib3mf: the scan has RGB, but %d colour groups and %d of %d triangles without colour" % (len(groups), uncoloured, nt))
        elif max(groups.values()) > nv:
            reasons.append("lib3mf: %d colours for %d vertices" % (max(groups.values()), nv))
    elif groups:
        reasons.append("lib3mf: %d colour groups, but the scan has no RGB" % len(groups))
    return reasons, vol


def check_trimesh(path, report):
    import trimesh
    reasons = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = trimesh.load(path, process=False)
    geoms = list(scene.geometry.values()) if hasattr(scene, "geometry") else [scene]
    if len(geoms) != 1:
        return ["trimesh: %d geometries, expected 1" % len(geoms)], None
    tm = geoms[0]
    if len(tm.vertices) != expected_vertices(report):
        reasons.append("trimesh: %d vertices, euler + triangles / 2 = %s" % (len(tm.vertices), expected_vertices(report)))
    unused = len(tm.vertices) - len(np.unique(np.asarray(tm.faces)))
    if unused:
        reasons.append("trimesh: %d unreferenced vertices" % unused)
    if len(tm.faces) != report.get("triangles"):
        reasons.append("trimesh: %d triangles, report %s" % (len(tm.faces), report.get("triangles")))
    if not tm.is_watertight:
        reasons.append("trimesh: not watertight")
    if not tm.is_winding_consistent:
        reasons.append("trimesh: winding not consistent")
    vol = float(tm.volume)
    want = report.get("triangulated_volume")
    if not isinstance(want, (int, float)) or not rel_close(vol, want, VOL_TOL_F64):
        reasons.append("trimesh: volume %.15g, report triangulated_volume %s (tol %g)" % (vol, want, VOL_TOL_F64))
    return reasons, vol


def check_file(path):
    try:
        with open(path + ".report.json") as fh:
            report = json.load(fh)
    except (OSError, ValueError) as e:
        return ["report %s.report.json: %s" % (os.path.basename(path), e)]
    try:
        with open(path + ".expect.json") as fh:
            expect = json.load(fh)
    except (OSError, ValueError):
        expect = {}
    if report.get("output_faces") != "triangles":
        return ["report says output_faces %r; 3MF holds triangles" % report.get("output_faces")]
    reasons = []
    for job in (lambda: check_lib3mf(path, report, scan_has_rgb(expect)), lambda: check_trimesh(path, report)):
        try:
            r, _ = job()
        except Exception as e:  # a crash in a reader is a failure, not a pass
            r = ["checker crashed: %s: %s" % (type(e).__name__, e)]
        reasons.extend(r)
    return reasons


def main(argv):
    if len(argv) != 2:
        print("usage: check_3mf.py DIR", file=sys.stderr)
        return 2
    d = argv[1]
    files = sorted(os.path.join(d, f) for f in os.listdir(d) if f.lower().endswith(".3mf")) if os.path.isdir(d) else []
    passed = failed = 0
    if not files:
        print("FAIL %s: no .3mf files" % d)
        failed += 1
    for path in files:
        reasons = check_file(path)
        if reasons:
            failed += 1
            print("FAIL %s: %s" % (os.path.basename(path), "; ".join(reasons)))
        else:
            passed += 1
            print("PASS %s" % os.path.basename(path))
    print("check_3mf: %d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
