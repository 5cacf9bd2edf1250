#!/usr/bin/env python3
"""selftest.py -- prove that the verify checks catch the traps (and pass good meshes).

Run with the verify venv python. Builds small meshes, writes them to a temp
dir in every format with a matching fake report, and runs check_mesh.py's
functions (and check_freecad.py via /usr/bin/python3 when FreeCAD is there),
and check_3mf.py's on hand-made 3MF packages.
"""

import json
import math
import os
import subprocess
import sys
import tempfile
from collections import Counter

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import meshfile  # noqa: E402
import check_mesh  # noqa: E402

PASSED = 0
FAILED = 0


def ok(cond, what):
    global PASSED, FAILED
    if cond:
        PASSED += 1
    else:
        FAILED += 1
        print("FAIL %s" % what)


# ------------------------------------------------------------------ meshes

def cube(o=(0.0, 0.0, 0.0), s=1.0):
    v = [(o[0] + x * s, o[1] + y * s, o[2] + z * s)
         for x in (0, 1) for y in (0, 1) for z in (0, 1)]  # index = 4x + 2y + z
    f = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    return v, f


def merge(a, b):
    """Union of two meshes, identifying vertices with equal coordinates."""
    verts = list(a[0])
    idx = {p: i for i, p in enumerate(verts)}
    faces = [list(f) for f in a[1]]
    remap = []
    for p in b[0]:
        if p not in idx:
            idx[p] = len(verts)
            verts.append(p)
        remap.append(idx[p])
    faces += [[remap[i] for i in f] for f in b[1]]
    return verts, faces


def tetra(o=(0.0, 0.0, 0.0)):
    v = [(o[0], o[1], o[2]), (o[0] + 1, o[1], o[2]), (o[0], o[1] + 1, o[2]), (o[0], o[1], o[2] + 1)]
    f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    return v, f


def star_cylinder(n=64, rows=5, quads=True):
    """Closed 'star' prism: non-convex n-gon caps, quad or tri side walls.

    Side: rows x n grid; caps are single polygons (like a full-turn object cap).
    """
    verts = []
    for r in range(rows):
        z = 0.7 * r
        for j in range(n):
            t = 2 * math.pi * j / n
            rad = 10.0 + (3.0 if j % 2 else 0.0) + 0.25 * r * (j % 3)  # non-planar quads
            verts.append((rad * math.cos(t) + 0.125, rad * math.sin(t) - 0.5, z))
    faces = []
    for r in range(rows - 1):
        for j in range(n):
            a, b = r * n + j, r * n + (j + 1) % n
            c, d = b + n, a + n
            if quads:
                faces.append([a, b, c, d])
            else:
                faces += [[a, b, c], [a, c, d]]
    faces.append(list(range(n))[::-1])                       # bottom, facing -z
    faces.append(list(range((rows - 1) * n, rows * n)))      # top, facing +z
    return verts, faces


def zero_area_cube():
    """Unit cube with the midpoint m of its edge 0-1 (the z edge at x = y = 0) inserted: face
    [0, 4, 5, 1] becomes the pentagon [0, 4, 5, 1, m] (edge 1 -> 0 now runs 1 -> m -> 0), and the
    triangle [1, 0, m], whose corners are collinear, closes the slit. Closed, oriented, manifold,
    one component, Euler 2, volume 1: only the zero-area check rejects it."""
    v, f = cube()
    v = v + [(0.0, 0.0, 0.5)]  # m = 8
    f = [list(x) for x in f]
    f[2] = [0, 4, 5, 1, 8]
    f.append([1, 0, 8])
    return v, f


def torus(n=8, m=6, big=3.0, small=1.0):
    """A closed quad torus (genus 1, Euler 0), outward oriented: the shape of a full-turn
    scene shell."""
    verts = []
    for i in range(n):
        a = 2 * math.pi * i / n
        for j in range(m):
            b = 2 * math.pi * j / m
            r = big + small * math.cos(b)
            verts.append((r * math.cos(a), r * math.sin(a), small * math.sin(b)))
    faces = []
    for i in range(n):
        for j in range(m):
            p, q = i * m + j, ((i + 1) % n) * m + j
            faces.append([p, q, q - j + (j + 1) % m, p - j + (j + 1) % m])
    return verts, faces


def fake_report(verts, faces, mode="object", kind="quad", closure="full"):
    rep, info = check_mesh.topology(verts, faces)
    euler = info["euler"] if info["euler"] is not None else 2
    return {
        "rows": 0, "cols": 0, "vertices": len(verts), "faces": len(faces),
        "triangles": len(meshfile.fan_triangulate(faces)),
        "faces_by_sides": {str(k): c for k, c in sorted(Counter(len(f) for f in faces).items())},
        "volume": meshfile.signed_volume(verts, faces),
        "area": meshfile.area(verts, faces),
        "closed": True, "oriented": True, "manifold": True,
        "euler": info["euler"], "genus": (2 - euler) // 2, "voids_filled": 0, "seconds": 0.0,
        "mode": mode, "kind": kind, "closure": closure, "components": 1,
    }


WRITERS = {
    "obj": lambda p, v, f: meshfile.write_obj(p, v, f),
    "neg.obj": lambda p, v, f: meshfile.write_obj(p, v, f, negative=True, slashes=True),
    "off": lambda p, v, f: meshfile.write_off(p, v, f),
    "c.off": lambda p, v, f: meshfile.write_off(p, v, f, color=True),
    "stl": lambda p, v, f: meshfile.write_stl(p, v, f),
    "ascii.stl": lambda p, v, f: meshfile.write_stl(p, v, f, ascii=True),
    "ply": lambda p, v, f: meshfile.write_ply(p, v, f, color=True),
    "ascii.ply": lambda p, v, f: meshfile.write_ply(p, v, f, fmt="ascii", color=True),
    "be.ply": lambda p, v, f: meshfile.write_ply(p, v, f, fmt="binary_big_endian",
                                                 vtype="float", itype="uint", extra=True),
    "uint.ply": lambda p, v, f: meshfile.write_ply(p, v, f, itype="uint", ctype="uint"),
}


def write_expect(path, mode="object", closure="full", kind="quad"):
    """The manifest run-matrix writes beside each output (what it must be)."""
    with open(path + ".expect.json", "w") as fh:
        json.dump({"mode": mode, "kind": kind, "closure": closure, "cap": "fan",
                   "format": path.rsplit(".", 1)[1], "scan": "selftest", "fixture": False}, fh)


def write_case(d, name, verts, faces, ext, report=None, mode="object", closure="full"):
    path = os.path.join(d, "%s.%s" % (name, ext))
    WRITERS[ext](path, verts, faces)
    write_expect(path, mode, closure)
    if report is None:
        if ext == "be.ply":  # float32 vertices: the report describes the stored mesh
            report = fake_report(*meshfile.read_ply(path))
        elif ext.endswith("stl"):
            # the report of an STL describes the (welded) triangle mesh
            wv, wf = meshfile.read_stl(path)
            report = fake_report(wv, wf)
            report["volume"] = meshfile.signed_volume(verts, faces)  # double truth
        else:
            report = fake_report(verts, faces)
        report["mode"], report["closure"] = mode, closure
    with open(path + ".report.json", "w") as fh:
        json.dump(report, fh)
    return path


# ------------------------------------------------------------------ tests

def test_parsers(d):
    for name, (v, f) in (("cube", cube()), ("star", star_cylinder()),
                         ("startri", star_cylinder(n=16, quads=False))):
        tris = meshfile.fan_triangulate(f)
        for ext in WRITERS:
            p = os.path.join(d, "parse-%s.%s" % (name, ext))
            WRITERS[ext](p, v, f)
            rv, rf = meshfile.read_mesh(p)
            if ext.endswith("stl"):
                tris = meshfile.fan_triangulate(f)
                p2 = p + ".v0fan.stl"
                meshfile.write_stl(p2, v, f, ascii=ext.startswith("ascii"), center_fan=False)
                rv, rf = meshfile.read_mesh(p2)
                ok(len(rf) == len(tris) and len(rv) == len(v),
                   "parse %s.%s: %d verts %d tris (want %d, %d)"
                   % (name, ext, len(rv), len(rf), len(v), len(tris)))
                ok(all(math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)
                       for t, u in zip(rf, tris) for i, j in zip(t, u)
                       for a, b in zip(rv[i], v[j])), "parse %s.%s: coordinates" % (name, ext))
            elif ext == "be.ply":  # float32 vertices
                ok(rf == f and all(math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6)
                                   for p1, p2 in zip(rv, v) for a, b in zip(p1, p2)),
                   "parse %s.%s" % (name, ext))
            else:
                ok(rf == f and rv == v, "parse %s.%s exact round trip" % (name, ext))
    # OBJ corner cases: a/b/c forms, vt/vn lines, negative indices, comments
    p = os.path.join(d, "forms.obj")
    with open(p, "w") as fh:
        fh.write("# c\nmtllib x.mtl\no a\nv 0 0 0\nv 1 0 0\nvt 0 0\nvn 0 0 1\nv 0 1 0\n"
                 "f 1/1/1 2//1 3/1\nv 0 0 1\nf -4 -1 -3 # tail\ns off\nf 2 4 3\nf 1 3 4\n")
    ok(meshfile.read_obj(p) == ([(0.0, 0, 0), (1.0, 0, 0), (0.0, 1, 0), (0.0, 0, 1)],
                                [[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]]),
       "obj a/b/c + negative indices")
    # OFF with counts on the header line
    p = os.path.join(d, "inline.off")
    with open(p, "w") as fh:
        fh.write("OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 255 0 0\n")
    ok(meshfile.read_off(p) == ([(0.0, 0, 0), (1.0, 0, 0), (0.0, 1, 0)], [[0, 1, 2]]),
       "off inline counts + face colour")
    # STL welding: +0.0 and -0.0 are the same point
    p = os.path.join(d, "zero.stl")
    meshfile.write_stl(p, [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (-0.0, 0.0, 0.0)],
                       [[0, 1, 2], [3, 2, 1]])
    ok(len(meshfile.read_stl(p)[0]) == 3, "stl welds +0/-0")
    # smoke test on shared PLY files (not closed solids): compare with trimesh's reader
    import numpy as np
    import trimesh
    for p in sorted(__import__("glob").glob(os.path.join(HERE, "..", "..", "shared", "data",
                                                         "meshes", "*.ply"))):
        v, f = meshfile.read_ply(p)
        tm = trimesh.load(p, process=False)
        ok(np.array_equal(np.asarray(v, dtype=np.float32), tm.vertices.astype(np.float32))
           and np.array_equal(np.asarray(f), tm.faces),
           "smoke %s matches trimesh's reader" % os.path.basename(p))


def expect(name, verts, faces, want_pass, must_mention=None, exts=("obj", "off", "stl"),
           mode="object", closure="full"):
    """Run check_mesh on the case in several formats and assert the verdict."""
    for ext in exts:
        path = write_case(TMP, name, verts, faces, ext, mode=mode, closure=closure)
        reasons = check_mesh.check_file(path)
        if want_pass:
            ok(not reasons, "%s.%s should PASS, got: %s" % (name, ext, "; ".join(reasons)))
        else:
            ok(bool(reasons), "%s.%s should FAIL but passed" % (name, ext))
            if must_mention and reasons:
                ok(any(must_mention in r for r in reasons),
                   "%s.%s: expected a reason with %r, got: %s"
                   % (name, ext, must_mention, "; ".join(reasons)))


def own_only(verts, faces):
    """Verdict of the own checks alone (no manifold3d/trimesh)."""
    return check_mesh.check_mesh_data(verts, faces, "obj", None, external=False)


def manifold3d_accepts(verts, faces):
    return not check_mesh.manifold3d_check(verts, meshfile.fan_triangulate(faces))[0]


def test_manifold3d_fan_trap():
    """A fan from vertex 0 of a non-convex cap makes manifold3d change the volume."""
    import numpy as np
    import manifold3d as m3
    v, f = star_cylinder()
    own = meshfile.signed_volume(v, f)
    fan = check_mesh.manifold3d_check(v, meshfile.fan_triangulate(f))[1]
    good = check_mesh.manifold3d_check(v, check_mesh.manifold3d_triangles(v, f))[1]
    ok(good is not None and check_mesh.rel_close(good, own, 1e-9),
       "manifold3d volume with proper cap triangulation %r == own %r" % (good, own))
    ok(fan is not None and not check_mesh.rel_close(fan, own, 1e-6),
       "trap documented: manifold3d re-meshes an overlapping fan (volume %r vs %r)" % (fan, own))
    # an STL whose non-convex cap is a vertex-0 fan (self-overlapping) must FAIL
    path = os.path.join(TMP, "star-v0fan.stl")
    meshfile.write_stl(path, v, f, center_fan=False)
    write_expect(path)
    wv, wf = meshfile.read_stl(path)
    rep = fake_report(wv, wf)
    with open(path + ".report.json", "w") as fh:
        json.dump(rep, fh)
    reasons = check_mesh.check_file(path)
    ok(any("manifold3d volume" in r for r in reasons),
       "STL with overlapping vertex-0 cap fan must FAIL, got %s" % reasons)


def test_traps():
    v, f = cube()
    expect("cube", v, f, True, exts=tuple(WRITERS))
    sv, sf = star_cylinder()
    expect("star", sv, sf, True, exts=tuple(WRITERS))
    sv, sf = star_cylinder(n=48, quads=False)
    expect("startri", sv, sf, True, exts=("obj", "ply", "stl"))
    # Per-output expectations (the manifest): traps that every judge and the report accept.
    expect("two-tets-apart", *merge(tetra(), tetra((3, 0, 0))), False, "components",
           exts=("obj",))
    expect("extra-shell", *merge(cube(), cube((3.0, 0.0, 0.0))), False, "components")
    cv, cf = cube((-1.0, -1.0, -1.0), 3.0)
    iv, if_ = cube()
    cavity = merge((cv, cf), (iv, [g[::-1] for g in if_]))  # a sealed, inward-facing void
    expect("sealed-cavity", *cavity, False, "components")
    expect("sealed-cavity", *cavity, False, "euler 4, expected 2", exts=("obj",))
    ok(not own_only(*cavity), "trap documented: the own edge/orientation/volume checks pass a "
       "sealed cavity (only the manifest's expectations catch it)")
    zv, zf = zero_area_cube()
    ok(not own_only(zv, zf), "trap documented: the own checks pass a closed cube with a "
       "zero-area triangle")
    expect("zero-area", zv, zf, False, "zero-area")
    tv_, tf_ = torus()
    expect("torus-scene-full", tv_, tf_, True, exts=("obj", "off", "stl"), mode="scene",
           closure="full")
    expect("torus-object", tv_, tf_, False, "euler 0, expected 2", exts=("obj",))
    expect("cube-scene-full", v, f, False, "euler 2, expected 0", exts=("obj",), mode="scene",
           closure="full")
    expect("cube-scene-sector", v, f, True, exts=("obj",), mode="scene", closure="sector")
    path = write_case(TMP, "nomanifest", v, f, "obj")
    os.remove(path + ".expect.json")
    ok(any("manifest" in r for r in check_mesh.check_file(path)), "mesh without manifest must fail")

    inv = [g[::-1] for g in f]
    expect("inside-out", v, inv, False, "signed volume")
    ok(bool(own_only(v, inv)), "own checks alone fail inside-out cube")
    ok(manifold3d_accepts(v, inv), "trap documented: manifold3d accepts an inside-out cube")

    ev, ef = merge(cube(), cube((1.0, 1.0, 0.0)))
    expect("edge-shared", ev, ef, False, "more than two faces")
    ok(any("more than two" in r for r in own_only(ev, ef)), "own checks: 4-face edge")
    ok(manifold3d_accepts(ev, ef), "trap documented: manifold3d accepts an edge with 4 faces")

    pv, pf = merge(cube(), cube((1.0, 1.0, 1.0)))
    expect("vertex-shared", pv, pf, False, "pinched")
    ok(any("pinched" in r for r in own_only(pv, pf)), "own checks: pinched cubes")
    ok(manifold3d_accepts(pv, pf), "trap documented: manifold3d accepts a pinched vertex")
    tv, tf = merge(tetra(), tetra((1.0, 0.0, 0.0)))  # touch at (1,0,0) only
    ok(len(tv) == 7, "tets share exactly one vertex")
    expect("tets-vertex", tv, tf, False, "pinched", exts=("obj",))

    ov, of = merge(cube(), cube((0.5, 0.5, 0.5)))
    ok(manifold3d_accepts(ov, of), "trap documented: manifold3d accepts overlapping parts")

    g = [list(x) for x in f]
    g[0] = g[0][::-1]
    expect("flipped-face", v, g, False, "same direction")
    expect("missing-face", v, f[:-1], False, "boundary")
    expect("repeat-vertex", v + [(0.5, 0.5, 1.0)], f[:5] + [[1, 5, 7, 8, 3, 8]], False,
           "repeat", exts=("obj",))
    expect("unreferenced", v + [(9.0, 9.0, 9.0)], f, False, "unreferenced", exts=("obj",))

    # report mismatches
    path = write_case(TMP, "badreport", v, f, "obj")
    good = json.load(open(path + ".report.json"))
    for key, val, hint in (("euler", 0, "euler"), ("vertices", 9, "vertices"),
                           ("faces", 5, "faces"), ("faces_by_sides", {"3": 12}, "faces_by_sides"),
                           ("volume", 1.0 + 1e-6, "volume"), ("closed", False, "closed")):
        rep = dict(good)
        rep[key] = val
        with open(path + ".report.json", "w") as fh:
            json.dump(rep, fh)
        reasons = check_mesh.check_file(path)
        ok(any(hint in r for r in reasons), "report %s=%r must fail, got %s" % (key, val, reasons))
    rep = dict(good)
    del rep["euler"]
    with open(path + ".report.json", "w") as fh:
        json.dump(rep, fh)
    ok(any("lacks" in r for r in check_mesh.check_file(path)), "missing report key must fail")
    path = write_case(TMP, "stlcount", v, f, "stl")
    rep = json.load(open(path + ".report.json"))
    rep["triangles"] = 11
    with open(path + ".report.json", "w") as fh:
        json.dump(rep, fh)
    ok(any("triangles" in r for r in check_mesh.check_file(path)), "STL triangle count mismatch")
    os.remove(path + ".report.json")
    ok(bool(check_mesh.check_file(path)), "mesh without report must fail")


def test_freecad():
    """check_freecad.py under /usr/bin/python3 on a good and a bad directory."""
    py = "/usr/bin/python3"
    if not os.path.isdir("/usr/lib/freecad-python3/lib"):
        ok(False, "FreeCAD not installed (/usr/lib/freecad-python3/lib)")
        return
    script = os.path.join(HERE, "check_freecad.py")
    good = os.path.join(TMP, "fc-good")
    bad = os.path.join(TMP, "fc-bad")
    os.makedirs(good)
    os.makedirs(bad)
    v, f = cube()
    sv, sf = star_cylinder()
    for ext in ("obj", "ply", "off", "stl", "ascii.stl"):
        write_case(good, "cube", v, f, ext)
        write_case(good, "star", sv, sf, ext)
    g = [list(x) for x in f]
    g[0] = g[0][::-1]
    write_case(bad, "flipped", v, g, "obj", fake_report(v, f))
    write_case(bad, "missing", v, f[:-1], "obj", fake_report(v, f))
    write_case(bad, "edge4", *merge(cube(), cube((1.0, 1.0, 0.0))), "obj")
    write_case(bad, "empty", [], [], "ply", fake_report(v, f))
    r = subprocess.run([py, script, good], capture_output=True, text=True)
    ok(r.returncode == 0 and "check_freecad: 10 passed, 0 failed" in r.stdout,
       "check_freecad good dir: rc=%d %s %s" % (r.returncode, r.stdout, r.stderr[-2000:]))
    r = subprocess.run([py, script, bad], capture_output=True, text=True)
    ok(r.returncode == 1 and "check_freecad: 0 passed, 4 failed" in r.stdout,
       "check_freecad bad dir: rc=%d %s %s" % (r.returncode, r.stdout, r.stderr[-2000:]))
    # mutation test: each of its checks (isSolid included) is the only one to catch some mesh
    r = subprocess.run([py, script, "--selftest"], capture_output=True, text=True)
    ok(r.returncode == 0 and "check_freecad selftest: 12 passed, 0 failed" in r.stdout,
       "check_freecad --selftest: rc=%d %s %s" % (r.returncode, r.stdout, r.stderr[-2000:]))


def _crashing_job(path):
    raise RuntimeError("checker bug")


def _run_dir(d, **kw):
    import contextlib
    import io
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        res = check_mesh.run_dir(d, **kw)
    return res, buf.getvalue()


def test_run_dir():
    """run_dir's counting: known-good and known-bad meshes, serial and in a process pool; a
    crashing checker and an orphan report count as failures, never as passes."""
    d = os.path.join(TMP, "empty-dir")
    os.makedirs(d)
    res, out = _run_dir(d)
    ok(res is False and "check_mesh: 0 passed, 1 failed" in out, "empty dir must fail")

    d = os.path.join(TMP, "counting")
    os.makedirs(d)
    v, f = cube()
    g = [list(x) for x in f]
    g[0] = g[0][::-1]
    write_case(d, "good", v, f, "obj")
    write_case(d, "good", *star_cylinder(), "ply")
    write_case(d, "flipped", v, g, "obj", fake_report(v, f))
    write_case(d, "inside-out", v, [x[::-1] for x in f], "off")
    write_case(d, "extra-shell", *merge(cube(), cube((3.0, 0.0, 0.0))), "stl")
    write_case(d, "zero-area", *zero_area_cube(), "obj")
    with open(os.path.join(d, "gone.obj.report.json"), "w") as fh:
        json.dump(fake_report(v, f), fh)  # a report whose mesh is missing
    old = os.environ.get("ORGMESH_VERIFY_JOBS")
    try:
        for jobs in ("1", "2"):
            os.environ["ORGMESH_VERIFY_JOBS"] = jobs
            res, out = _run_dir(d)
            ok(res is False and out.rstrip().endswith("check_mesh: 2 passed, 5 failed"),
               "run_dir counting (jobs %s): want 2 passed, 5 failed, got %r" % (jobs, out[-300:]))
            for name in ("flipped.obj", "inside-out.off", "extra-shell.stl", "zero-area.obj",
                         "gone.obj"):
                ok("FAIL %s:" % name in out, "run_dir (jobs %s) must list FAIL %s" % (jobs, name))
            for name in ("good.obj", "good.ply"):
                ok("PASS %s" % name in out, "run_dir (jobs %s) must list PASS %s" % (jobs, name))
            res, out = _run_dir(d, job=_crashing_job)
            ok(res is False and "check_mesh: 0 passed, 7 failed" in out,
               "a crashing checker must count every file as failed (jobs %s), got %r"
               % (jobs, out[-200:]))
    finally:
        if old is None:
            os.environ.pop("ORGMESH_VERIFY_JOBS", None)
        else:
            os.environ["ORGMESH_VERIFY_JOBS"] = old


def wedge_ring(cols=6, rad=2.0, h=1.0):
    """Object-mode volume elements of one row band on a full turn, in orgmesh's wedge order
    (axis_i, p[i][j+1], p[i][j], axis_i+1, p[i+1][j+1], p[i+1][j]), and their exact volume."""
    pts = [(rad * math.cos(2 * math.pi * j / cols), rad * math.sin(2 * math.pi * j / cols), z)
           for z in (0.0, h) for j in range(cols)]
    pts += [(0.0, 0.0, 0.0), (0.0, 0.0, h)]
    o0, o1 = 2 * cols, 2 * cols + 1
    cells = [[o0, (j + 1) % cols, j, o1, cols + (j + 1) % cols, cols + j] for j in range(cols)]
    vol = cols * 0.5 * rad * rad * math.sin(2 * math.pi / cols) * h
    return pts, cells, vol


def test_elements():
    """check_elements.py on a good wedge ring, an inverted wedge and a crack (one wedge on
    copies of two shared nodes: count, volume and orientation all right, only conformity
    catches it)."""
    import meshio
    import check_elements
    d = os.path.join(TMP, "elements")
    os.makedirs(d)

    def case(name, pts, cells, vol):
        path = os.path.join(d, "%s.elements-object.vtu" % name)
        # orgmesh writes object-mode wedges as hexahedra with the axis edge collapsed,
        # o0 a b o0 o1 d c o1 (a before b counter-clockwise from above), which VTK 9.6, 9.7 and
        # meshio all read positive; wedge_ring lists (o0, b, a, o1, c, d), the pre-9.7 order.
        hexes = [[w[0], w[2], w[1], w[0], w[3], w[5], w[4], w[3]] for w in cells]
        meshio.write(path, meshio.Mesh(pts, [("hexahedron", hexes)]))
        with open(os.path.join(d, "%s.elements-object-quad.ply.report.json" % name), "w") as fh:
            json.dump({"rows": 2, "cols": 6, "closure": "full", "volume": vol,
                       "sampling": "sequential"}, fh)
        return check_elements.check(path)

    pts, cells, vol = wedge_ring()
    r = case("good", pts, cells, vol)
    ok(not r, "check_elements: good wedge ring must pass, got %s" % r)
    inv = [list(c) for c in cells]
    c = inv[0]
    inv[0] = [c[0], c[2], c[1], c[3], c[5], c[4]]
    r = case("inverted", pts, inv, vol)
    ok(any("non-positive VTK volume" in x for x in r),
       "check_elements: an inverted wedge must fail on its volume, got %s" % r)
    crack = [list(c) for c in cells]
    a, b = crack[0][1], crack[0][4]  # wedge 0's nodes shared with wedge 1
    pts2 = pts + [pts[a], pts[b]]
    crack[0][1], crack[0][4] = len(pts), len(pts) + 1
    r = case("crack", pts2, crack, vol)
    ok(bool(r) and all("exterior surface" in x or "share their position" in x for x in r),
       "check_elements: a crack (unshared face) must fail on conformity only, got %s" % r)
    ok(any("exterior surface has 20 faces" in x for x in r),
       "check_elements: the crack shows as 2 extra exterior faces, got %s" % r)


def test_reader_matrix():
    """The reader matrix's own machinery: the triangulation mapping, the Open3D ear-test
    replay and that every expected failure is predicted both ways."""
    import reader_matrix as rm
    v, f = cube()
    tris = meshfile.fan_triangulate(f)
    delta, err = rm.triangulation_check(v, f, v, tris, False)
    ok(not err and abs(delta) < 1e-15, "triangulation_check: the fan itself, got %r %r" % (delta, err))
    other = [(q[1], q[2], q[3]) for q in f] + [(q[0], q[1], q[3]) for q in f]
    delta, err = rm.triangulation_check(v, f, v, other, False)
    ok(not err and abs(delta) < 1e-15, "triangulation_check: other diagonals of planar quads")
    sv, sf = star_cylinder()  # non-planar sheet quads
    q = sf[70]                # split along its other diagonal
    alt = [(q[1], q[2], q[3]), (q[0], q[1], q[3])] + meshfile.fan_triangulate(sf[:70] + sf[71:])
    delta, err = rm.triangulation_check(sv, sf, sv, alt, False)
    want = (meshfile.signed_volume(sv, [[q[1], q[2], q[3]], [q[0], q[1], q[3]]])
            - meshfile.signed_volume(sv, [q]))
    ok(not err and abs(want) > 1e-3 and abs(delta - want) < 1e-12,
       "triangulation_check: exact volume change of another split, got %r want %r" % (delta, want))
    bad = [tuple(reversed(tris[0]))] + tris[1:]
    ok(any("against" in e for e in rm.triangulation_check(v, f, v, bad, False)[1]),
       "triangulation_check: a reversed triangle")
    ok(any("not split" in e for e in rm.triangulation_check(v, f, v, tris[:-1], False)[1]),
       "triangulation_check: a missing triangle")
    ok(any("lies in 0 polygons" in e
           for e in rm.triangulation_check(v, f, v, [(0, 1, 7)] + tris[1:], False)[1]),
       "triangulation_check: a triangle across the solid")
    ok(any("no vertex" in e for e in rm.triangulation_check(v, f, [(9, 9, 9)] + v[1:], tris,
                                                             False)[1]),
       "triangulation_check: a vertex that is not in the file")
    # Open3D's XY-only ear test: a vertical rectangle whose projection is a segment is split
    # or refused depending on rounding; a horizontal square always has an ear.
    ok(not rm.open3d_ear_clipping_fails([(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)],
                                        [0, 1, 2, 3]), "ear clipping: a horizontal square")
    # every rule's prediction and the matrix verdict, on a fake info
    info = {"sides": Counter({3: 10, 4: 5}), "colors": False, "open3d_no_ear": False}
    ok(rm.predicted_failure("trimesh", "ply", info) == "trimesh-ply-mixed"
       and rm.predicted_failure("trimesh", "ascii.ply", info) is None
       and rm.predicted_failure("meshio", "off", info) == "meshio-off-polygons"
       and rm.predicted_failure("vtk", "off", info) is None,
       "reader_matrix rules: predictions on a triangle + quad mesh")
    good = {"want_volume": 1.0, "fmt": "obj", "want_sides": {3: 12}, "want_triangles": 12}
    ok(not rm.judge("trimesh", good, {"ok": True, "volume": 1.0, "sides": {"3": 12}}),
       "reader_matrix judge: an agreeing reading")
    ok(rm.judge("trimesh", good, {"ok": True, "volume": 1.0 + 1e-6, "sides": {"3": 12}}),
       "reader_matrix judge: a volume off by 1e-6 in a double format")
    ok(rm.judge("trimesh", good, {"ok": True, "volume": 1.0, "sides": {"3": 11}}),
       "reader_matrix judge: a triangle missing")
    ok(rm.judge("vtk", good, {"ok": True, "volume": 1.0, "sides": {"4": 6}}),
       "reader_matrix judge: polygons other than the report's")
    ok(rm.judge("meshio", good, {"ok": False, "error": "x"}), "reader_matrix judge: a failed read")


def test_check_3mf():
    """check_3mf.py (lib3mf and trimesh) passes a good package and catches each trap: a
    reversed triangle, a missing one, a volume off by 1e-6, the wrong unit, missing colours."""
    import zipfile
    import check_3mf
    v, f = cube(s=2.0)
    tris = meshfile.fan_triangulate(f)
    side = os.path.join(TMP, "rgbscan.json")
    with open(side, "w") as fh:
        json.dump({"rgb": "rgbscan.rgb.npy"}, fh)

    def package(name, tris, colours=True, unit="millimeter", units="mm", volume=8.0):
        path = os.path.join(TMP, name + ".3mf")
        m = ['<?xml version="1.0" encoding="UTF-8"?>',
             '<model unit="%s" xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02" '
             'xmlns:m="http://schemas.microsoft.com/3dmanufacturing/material/2015/02"><resources>' % unit]
        if colours:
            m.append('<m:colorgroup id="2"><m:color color="#FF0000"/><m:color color="#00FF00"/></m:colorgroup>')
        m.append('<object id="1" type="model"%s><mesh><vertices>' % (' pid="2" pindex="0"' if colours else ""))
        m += ['<vertex x="%r" y="%r" z="%r"/>' % p for p in v]
        m.append("</vertices><triangles>")
        m += ['<triangle v1="%d" v2="%d" v3="%d"%s/>' % (a, b, c, ' p1="%d" p2="0" p3="1"' % (a % 2) if colours else "")
              for a, b, c in tris]
        m.append('</triangles></mesh></object></resources><build><item objectid="1"/></build></model>')
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("[Content_Types].xml", '<?xml version="1.0" encoding="UTF-8"?><Types xmlns="http://schemas.openxmlformats.org/package/2006/content-types"><Default Extension="rels" ContentType="application/vnd.openxmlformats-package.relationships+xml"/><Default Extension="model" ContentType="application/vnd.ms-package.3dmanufacturing-3dmodel+xml"/></Types>')
            z.writestr("_rels/.rels", '<?xml version="1.0" encoding="UTF-8"?><Relationships xmlns="http://schemas.openxmlformats.org/package/2006/relationships"><Relationship Target="/3D/3dmodel.model" Id="rel0" Type="http://schemas.microsoft.com/3dmanufacturing/2013/01/3dmodel"/></Relationships>')
            z.writestr("3D/3dmodel.model", "\n".join(m))
        report = {"vertices": 8, "triangles": 12, "euler": 2, "triangulated_volume": volume, "units": units,
                  "output_faces": "triangles"}
        with open(path + ".report.json", "w") as fh:
            json.dump(report, fh)
        with open(path + ".expect.json", "w") as fh:
            json.dump({"scan": os.path.join(TMP, "rgbscan.npy")}, fh)
        return check_3mf.check_file(path)

    r = package("good", tris)
    ok(not r, "check_3mf: a good cube package must pass, got %s" % r)
    r = package("reversed", [tuple(reversed(tris[0]))] + tris[1:])
    ok(any("lib3mf: not manifold and oriented" in x for x in r) and any("winding" in x for x in r),
       "check_3mf: a reversed triangle must fail both readers, got %s" % r)
    r = package("missing", tris[:-1])
    ok(any("lib3mf: 11 triangles" in x for x in r) and any("trimesh: not watertight" in x for x in r),
       "check_3mf: a missing triangle must fail both readers, got %s" % r)
    r = package("volume", tris, volume=8.0 * (1 + 1e-6))
    ok(len(r) == 1 and r[0].startswith("trimesh: volume"),
       "check_3mf: a volume off by 1e-6 fails the double-precision reading only, got %s" % r)
    r = package("unit", tris, units="in")
    ok(len(r) == 1 and "unit" in r[0], "check_3mf: the wrong unit, got %s" % r)
    r = package("nocolour", tris, colours=False)
    ok(len(r) == 1 and "has RGB" in r[0], "check_3mf: a scan with RGB written without colours, got %s" % r)


def test_check_intervals():
    """check_intervals.py passes a good result set and fails each trap: an open box, a
    reversed face (manifold3d alone accepts an inside-out mesh), two cubes sharing a corner
    vertex index (a pinched vertex manifold3d accepts), a volume off by 1e-6, a missing
    manifest, and a manifest with nothing in it."""
    import check_intervals
    d = os.path.join(TMP, "intervals")

    def run(meshes):
        import shutil
        shutil.rmtree(d, ignore_errors=True)
        os.makedirs(d)
        manifest = []
        for k, (v, f, vol) in enumerate(meshes):
            name = "r%d.ply" % k
            with open(os.path.join(d, name), "w") as fh:
                fh.write("ply\nformat ascii 1.0\nelement vertex %d\nproperty double x\nproperty double y\n"
                         "property double z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n"
                         % (len(v), len(f)))
                fh.writelines("%r %r %r\n" % p for p in v)
                fh.writelines("%d %s\n" % (len(x), " ".join(map(str, x))) for x in f)
            manifest.append({"file": name, "case": "selftest", "op": "x", "volume": vol})
        if meshes is not None:
            with open(os.path.join(d, "manifest.json"), "w") as fh:
                json.dump(manifest, fh)
        old = sys.argv
        sys.argv = ["check_intervals.py", d]
        try:
            return check_intervals.main()
        finally:
            sys.argv = old

    v, f = cube(s=2.0)
    ok(run([(v, f, 8.0)]) == 0, "check_intervals: a good cube must pass")
    ok(run([(v, f[:-1], 8.0)]) == 1, "check_intervals: an open box must fail")
    ok(run([(v, [list(reversed(x)) for x in f], -8.0)]) == 1, "check_intervals: an inside-out cube must fail")
    a = cube()
    b = cube(o=(1.0, 1.0, 1.0))
    # b's corner (0,0,0) is a's corner (1,1,1): one index shared, a pinched vertex.
    verts = list(a[0]) + [p for p in b[0] if p != (1.0, 1.0, 1.0)]
    idx = {p: i for i, p in enumerate(verts)}
    faces = [list(x) for x in a[1]] + [[idx[b[0][i]] for i in x] for x in b[1]]
    ok(run([(verts, faces, 2.0)]) == 1, "check_intervals: two cubes pinched at a shared vertex must fail")
    ok(run([(v, f, 8.0 * (1 + 1e-6))]) == 1, "check_intervals: a volume off by 1e-6 must fail")
    import shutil
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    old = sys.argv
    sys.argv = ["check_intervals.py", d]
    try:
        ok(check_intervals.main() == 1, "check_intervals: a missing manifest must fail")
    finally:
        sys.argv = old
    ok(run([]) == 1, "check_intervals: an empty manifest must fail (nothing judged)")


def main():
    global TMP
    with tempfile.TemporaryDirectory(prefix="orgmesh-selftest-") as TMP:
        for t in (test_parsers, test_traps, test_manifold3d_fan_trap, test_run_dir, test_elements,
                  test_reader_matrix, test_check_3mf, test_check_intervals, test_freecad):
            try:
                t(TMP) if t is test_parsers else t()
            except Exception as e:
                import traceback
                traceback.print_exc()
                ok(False, "%s crashed: %s" % (t.__name__, e))
    print("selftest: %d passed, %d failed" % (PASSED, FAILED))
    return 0 if FAILED == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
