#!/usr/bin/python3
"""check_freecad.py DIR -- FreeCAD's mesh kernel as an extra judge.

Run with Debian's /usr/bin/python3 (package freecad-python3). The mesh is
built from our own parse (meshfile.py), fan-triangulated, via addFacets:
FreeCAD's OBJ reader silently drops faces with > 4 vertices and its PLY
reader reads polygon faces as 0 faces (and an empty mesh reports isSolid),
so its readers must not be used. FreeCAD merges coincident points.
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.append("/usr/lib/freecad-python3/lib")

import meshfile  # noqa: E402
from check_mesh import find_mesh_files, orphan_reports, rel_close  # noqa: E402

# FreeCAD stores float32 points and accumulates its unsigned volume in float32: measured
# -3.2e-3 relative on the 643k-triangle Fran scene solid (whose own double-precision volume from
# the same float32 points agrees with the report to 5e-6). The exact volume checks are
# check_mesh.py (own, manifold3d, trimesh: 1e-9 for double formats); this one is a sanity bound.
VOL_TOL = 1e-2


def freecad_check(verts, faces, report_volume=None):
    import FreeCAD  # noqa: F401  (must come before Mesh)
    import Mesh
    tris = meshfile.fan_triangulate(faces)
    if not tris:
        return ["no triangles"]
    facets = [(verts[a], verts[b], verts[c]) for a, b, c in tris]
    m = Mesh.Mesh()
    m.addFacets(facets)
    reasons = []
    if m.CountFacets != len(tris):
        reasons.append("FreeCAD has %d facets, expected %d" % (m.CountFacets, len(tris)))
    if not m.isSolid():
        reasons.append("FreeCAD: not solid")
    if m.hasNonManifolds():
        reasons.append("FreeCAD: non-manifolds")
    if m.hasNonUniformOrientedFacets():
        reasons.append("FreeCAD: %d non-uniformly oriented facets"
                       % m.countNonUniformOrientedFacets())
    vol = m.Volume
    if report_volume is not None:
        if not (isinstance(report_volume, (int, float)) and report_volume > 0):
            reasons.append("report volume %r not positive" % (report_volume,))
        elif not rel_close(vol, report_volume, VOL_TOL):
            reasons.append("FreeCAD volume %.9g != report %.9g (tol %g)"
                           % (vol, report_volume, VOL_TOL))
    elif not vol > 0:
        reasons.append("FreeCAD volume %.9g" % vol)
    return reasons


def check_file(path):
    rpath = path + ".report.json"
    try:
        with open(rpath) as fh:
            report = json.load(fh)
            report = meshfile.report_for_file(path, report)
    except FileNotFoundError:
        return ["no report %s" % os.path.basename(rpath)]
    except ValueError as e:
        return ["report is not valid JSON: %s" % e]
    if not isinstance(report, dict) or "volume" not in report:
        return ["report has no volume"]
    try:
        verts, faces = meshfile.read_mesh(path)
    except (meshfile.MeshFormatError, ValueError, IndexError, OSError) as e:
        return ["parse error: %s" % e]
    n = len(verts)
    if any(min(f) < 0 or max(f) >= n for f in faces if f):
        return ["out-of-range vertex indices"]
    return freecad_check(verts, faces, report["volume"])


def main(argv):
    if len(argv) != 2:
        print("usage: check_freecad.py DIR", file=sys.stderr)
        return 2
    d = argv[1]
    try:
        import FreeCAD  # noqa: F401
        import Mesh  # noqa: F401
    except ImportError as e:
        print("FAIL FreeCAD not importable (%s); install freecad-python3" % e)
        print("check_freecad: 0 passed, 1 failed")
        return 1
    files = find_mesh_files(d) if os.path.isdir(d) else []
    passed = failed = 0
    if not files:
        print("FAIL %s: no mesh files" % d)
        failed += 1
    results = {m: ["report without mesh file"] for m in
               (orphan_reports(d) if os.path.isdir(d) else [])}
    for path in files:
        try:
            results[path] = check_file(path)
        except Exception as e:
            results[path] = ["checker crashed: %s: %s" % (type(e).__name__, e)]
    for path in sorted(results):
        name = os.path.basename(path)
        if results[path]:
            failed += 1
            print("FAIL %s: %s" % (name, "; ".join(results[path])))
        else:
            passed += 1
            print("PASS %s" % name)
    print("check_freecad: %d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
