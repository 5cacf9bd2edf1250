#!/usr/bin/python3
"""check_freecad.py DIR -- FreeCAD's mesh kernel as an extra judge.

Run with Debian's /usr/bin/python3 (package freecad-python3). The mesh is
built from our own parse (meshfile.py), fan-triangulated, via addFacets:
FreeCAD's OBJ reader silently drops faces with > 4 vertices and its PLY
reader reads polygon faces as 0 faces (and an empty mesh reports isSolid),
so its readers must not be used. FreeCAD merges coincident points.

addFacets builds the points by coordinates through a comparator with a per-coordinate
tolerance (1e-5), which is not a strict weak ordering: where vertices differ by less than that
in one coordinate and chain, it inserts a point twice and the mesh opens (measured on merges of
scans about several axes: 37,245 points for 37,244, "not solid"), while FreeCAD's own readers of
the same triangle file give the right points and a solid. So a triangle-only STL, PLY or OFF
that fails through addFacets is judged again through FreeCAD's reader (what a FreeCAD user
opening the file gets); the failure is reported when that fails too.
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


# The checks, by name: each catches a mesh that all the others pass (proved by --selftest,
# which runs freecad_check with each one disabled on a mesh that only it rejects).
CHECKS = ("facets", "isSolid", "nonmanifold", "orientation", "volume")


def freecad_check(verts, faces, report_volume=None, disabled=()):
    """Failure reasons from FreeCAD's mesh kernel; `disabled` names CHECKS to skip (self-test)."""
    import FreeCAD  # noqa: F401  (must come before Mesh)
    import Mesh
    tris = meshfile.fan_triangulate(faces)
    if not tris:
        return ["no triangles"]
    facets = [(verts[a], verts[b], verts[c]) for a, b, c in tris]
    m = Mesh.Mesh()
    m.addFacets(facets)
    reasons = []
    # FreeCAD drops degenerate facets (a repeated point) on the way in.
    if "facets" not in disabled and m.CountFacets != len(tris):
        reasons.append("FreeCAD has %d facets, expected %d" % (m.CountFacets, len(tris)))
    if "isSolid" not in disabled and not m.isSolid():
        reasons.append("FreeCAD: not solid")
    if "nonmanifold" not in disabled and m.hasNonManifolds():
        reasons.append("FreeCAD: non-manifolds")
    if "orientation" not in disabled and m.hasNonUniformOrientedFacets():
        reasons.append("FreeCAD: %d non-uniformly oriented facets"
                       % m.countNonUniformOrientedFacets())
    vol = m.Volume
    if "volume" in disabled:
        pass
    elif report_volume is not None:
        if not (isinstance(report_volume, (int, float)) and report_volume > 0):
            reasons.append("report volume %r not positive" % (report_volume,))
        elif not rel_close(vol, report_volume, VOL_TOL):
            reasons.append("FreeCAD volume %.9g != report %.9g (tol %g)"
                           % (vol, report_volume, VOL_TOL))
    elif not vol > 0:
        reasons.append("FreeCAD volume %.9g" % vol)
    return reasons


def _cube(o=(0.0, 0.0, 0.0)):
    v = [(o[0] + x, o[1] + y, o[2] + z) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    f = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return v, f


def _merge(a, b):
    verts = list(a[0])
    idx = {p: i for i, p in enumerate(verts)}
    faces = [list(f) for f in a[1]]
    remap = []
    for p in b[0]:
        if p not in idx:
            idx[p] = len(verts)
            verts.append(p)
        remap.append(idx[p])
    return verts, faces + [[remap[i] for i in f] for f in b[1]]


def selftest():
    """Mutation test of freecad_check: a good cube passes; for each check, a mesh that only that
    check rejects fails with every check on and passes with that one disabled. (Face 0 of the
    unit cube at the origin lies in the plane x = 0, so removing or flipping it leaves FreeCAD's
    volume, taken about the origin, at 1.)"""
    v, f = _cube()
    flipped = [list(x) for x in f]
    flipped[0] = flipped[0][::-1]
    only = {
        "facets": ((v, f + [[0, 0, 1]]), 1.0),        # a degenerate facet FreeCAD drops
        "isSolid": ((v, f[1:]), 1.0),                 # open: the x = 0 face missing
        "nonmanifold": (_merge(_cube(), _cube((1.0, 1.0, 0.0))), 2.0),  # an edge with 4 faces
        "orientation": ((v, flipped), 1.0),           # the x = 0 face flipped
        "volume": ((v, f), 2.0),                      # a good cube, a wrong report
    }
    passed = failed = 0

    def ok(cond, what):
        nonlocal passed, failed
        if cond:
            passed += 1
        else:
            failed += 1
            print("FAIL %s" % what)

    r = freecad_check(v, f, 1.0)
    ok(not r, "good cube must pass, got %s" % r)
    ok(set(only) == set(CHECKS), "a fixture for every check")
    for name in CHECKS:
        (mv, mf), vol = only[name]
        r = freecad_check(mv, mf, vol)
        ok(bool(r), "%s fixture must fail with every check on" % name)
        r = freecad_check(mv, mf, vol, disabled=(name,))
        ok(not r, "%s fixture must pass without the %s check (only it catches this), got %s"
           % (name, name, r))
    print("check_freecad selftest: %d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 else 1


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
    reasons = freecad_check(verts, faces, report["volume"])
    if reasons and path.lower().endswith((".stl", ".ply", ".off")) and all(len(f) == 3 for f in faces):
        again = freecad_reader_check(path, len(faces), report["volume"])
        if not again:
            return []
        return reasons + ["FreeCAD's reader: " + r for r in again]
    return reasons


def freecad_reader_check(path, triangles, report_volume):
    """The same checks on the mesh FreeCAD's own reader makes of a triangle file."""
    import FreeCAD  # noqa: F401  (must come before Mesh)
    import Mesh
    m = Mesh.Mesh(path)
    reasons = []
    if m.CountFacets != triangles:
        reasons.append("FreeCAD has %d facets, expected %d" % (m.CountFacets, triangles))
    if not m.isSolid():
        reasons.append("FreeCAD: not solid")
    if m.hasNonManifolds():
        reasons.append("FreeCAD: non-manifolds")
    if m.hasNonUniformOrientedFacets():
        reasons.append("FreeCAD: %d non-uniformly oriented facets" % m.countNonUniformOrientedFacets())
    if not rel_close(m.Volume, report_volume, VOL_TOL):
        reasons.append("FreeCAD volume %.9g != report %.9g (tol %g)" % (m.Volume, report_volume, VOL_TOL))
    return reasons


def main(argv):
    if len(argv) != 2:
        print("usage: check_freecad.py DIR | --selftest", file=sys.stderr)
        return 2
    if argv[1] == "--selftest":
        return selftest()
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
