#!/usr/bin/env python3
"""check_mesh.py DIR -- verify every mesh file in DIR against its FILE.report.json and what it
must be (FILE.expect.json, written by verify/run-matrix: mode, closure, kind).

Per-output expectations, independent of the program's report: one connected component, Euler
characteristic 2 (object mode, or a scene sector) or 0 with genus 1 (a full-turn scene: the
shell between sheet and cut-off cylinder is a torus), no zero-area face, no pinched vertex, a
positive volume. Then three independent judges, each needed because the others miss traps:
  * own checks on the polygon face list (edge use, orientation, repeated
    vertices, pinched vertices, positive signed volume, Euler, counts);
  * manifold3d (status NoError, volume);
  * trimesh (is_watertight, is_winding_consistent, volume).
Run with the verify venv python (needs numpy, manifold3d, trimesh).
"""

import json
import math
import os
import sys
import warnings
from collections import Counter

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meshfile  # noqa: E402

MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off")
KINDS = ("tri-alt", "quad", "tri", "hex", "trapezoid", "rhombus", "mixed")
MODES = ("object", "scene")
# relative volume tolerances: polygon formats store doubles exactly, STL float32
VOL_TOL = {"stl": 1e-5, "obj": 1e-9, "ply": 1e-9, "off": 1e-9}
# area: fan triangles for faces of <= 4 sides, vector area for larger (planar) polygons
AREA_TOL = VOL_TOL  # same convention as the Rust report: exact up to storage precision


# A face whose area is below ZERO_AREA_REL x (bounding-box diagonal)^2 has collapsed to a
# segment or a point (repeated positions, collinear corners). Our smallest legitimate faces are
# above 5e-8 of it (measured on the run-matrix outputs up to 30 MB: 9.0e-8, a quad of the
# 512 x 1024 bunny scan), and float32 STL rounding moves areas by ~1e-7 relative: 1e-12 sits far
# below both and far above the rounding noise of a truly degenerate face (~1e-16).
ZERO_AREA_REL = 1e-12


def expected_topology(expect):
    """(euler, genus) a single closed shell of this mode and closure must have; a manifest's own
    "genus" (a merge of scans about several axes: a torus is a ring) wins."""
    if isinstance(expect.get("genus"), int):
        return 2 - 2 * expect["genus"], expect["genus"]
    if expect.get("mode") == "scene" and expect.get("closure") == "full":
        return 0, 1
    return 2, 0


def rel_close(a, b, tol):
    return abs(a - b) <= tol * max(abs(a), abs(b), 1e-300)


# ------------------------------------------------------------------ own checks

def topology(verts, faces):
    """Own combinatorial checks on the polygon face list.

    Returns (reasons, info); info has V, E, F, euler, sides (Counter).
    """
    n = len(verts)
    reasons = []
    info = {"V": n, "F": len(faces), "E": None, "euler": None,
            "sides": Counter(len(f) for f in faces)}
    if not faces:
        return ["mesh has no faces"], info
    small = sum(1 for f in faces if len(f) < 3)
    if small:
        reasons.append("%d faces with < 3 vertices" % small)
    out_of_range = sum(1 for f in faces if f and (min(f) < 0 or max(f) >= n))
    if out_of_range:
        reasons.append("%d faces with out-of-range vertex indices" % out_of_range)
        return reasons, info
    repeats = sum(1 for f in faces if len(set(f)) != len(f))
    if repeats:
        reasons.append("%d faces repeat a vertex" % repeats)

    directed = Counter()
    where = {}  # half-edge key -> (face index, position of its tail in the face)
    for fi, f in enumerate(faces):
        k = len(f)
        for i in range(k):
            key = f[i] * n + f[(i + 1) % k]
            directed[key] += 1
            where[key] = (fi, i)

    boundary = flipped = nonmanifold = 0
    edges = 0
    for key, c_ab in directed.items():
        a, b = divmod(key, n)
        rkey = b * n + a
        c_ba = directed.get(rkey, 0)
        if a > b and c_ba:
            continue  # counted from the other direction
        edges += 1
        total = c_ab + c_ba
        if c_ab == 1 and c_ba == 1:
            continue
        if total == 1:
            boundary += 1
        elif total == 2:
            flipped += 1
        else:
            nonmanifold += 1
    info["E"] = edges
    info["euler"] = n - edges + len(faces)
    if boundary:
        reasons.append("%d boundary edges (used by one face: not closed)" % boundary)
    if flipped:
        reasons.append("%d edges used twice in the same direction (inconsistent orientation)"
                       % flipped)
    if nonmanifold:
        reasons.append("%d edges used by more than two faces" % nonmanifold)

    used = [False] * n
    for f in faces:
        for v in f:
            used[v] = True
    unused = used.count(False)
    if unused:
        reasons.append("%d unreferenced vertices" % unused)

    if not (boundary or flipped or nonmanifold or repeats or small):
        # Each half-edge has exactly one twin: walk the fan around every vertex.
        # next(a->b in face f) = a->p, where p precedes a in f (twin of p->a).
        cycles = [0] * n
        seen = set()
        for start in where:
            if start in seen:
                continue
            a = start // n
            cycles[a] += 1
            h = start
            while h not in seen:
                seen.add(h)
                fi, i = where[h]
                h = a * n + faces[fi][i - 1]
        pinched = sum(1 for c in cycles if c > 1)
        if pinched:
            reasons.append("%d pinched vertices (faces around them form >1 fan)" % pinched)
    return reasons, info


def components(n, faces):
    """Number of connected components of the faces (joined through shared vertices)."""
    parent = list(range(n))

    def find(x):
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    used = set()
    for f in faces:
        r = find(f[0])
        used.update(f)
        for v in f[1:]:
            rv = find(v)
            if rv != r:
                parent[rv] = r
    return len({find(v) for v in used})


def zero_area_faces(verts, faces):
    """Faces whose area (meshfile.area's convention) is below ZERO_AREA_REL x diagonal^2."""
    if not verts:
        return 0
    lo = [min(p[k] for p in verts) for k in range(3)]
    hi = [max(p[k] for p in verts) for k in range(3)]
    diag2 = sum((h - l) ** 2 for h, l in zip(hi, lo))
    tol = ZERO_AREA_REL * diag2
    return sum(1 for f in faces
               if (meshfile.fan_area(verts, f) if len(f) <= 4 else meshfile.polygon_area(verts, f))
               <= tol)


def expectation_check(verts, faces, info, expect):
    """Failure reasons against what the output must be (its manifest), not the report."""
    reasons = []
    euler, genus = expected_topology(expect)
    comps = components(len(verts), faces)
    if comps != 1:
        reasons.append("%d connected components, expected 1" % comps)
    if info["euler"] is not None and info["euler"] != euler:
        reasons.append("euler %d, expected %d for a %s %s (genus %d)"
                       % (info["euler"], euler, expect.get("closure"), expect.get("mode"), genus))
    z = zero_area_faces(verts, faces)
    if z:
        reasons.append("%d zero-area faces (area <= %g x bounding-box diagonal^2)"
                       % (z, ZERO_AREA_REL))
    return reasons


# ------------------------------------------------------------------ external judges

def manifold3d_triangles(verts, faces):
    """Triangles for manifold3d: fan for triangles/quads and non-planar polygons, and a
    proper planar triangulation (manifold3d.triangulate in the polygon's Newell plane) for
    larger planar polygons. A fan from vertex 0 of a non-convex n-gon (e.g. a cap)
    overlaps itself, and manifold3d silently re-meshes such input and then
    reports a different volume."""
    import numpy as np
    import manifold3d as m3
    tris = []
    for f in faces:
        if len(f) <= 4:
            tris.extend(meshfile.fan_triangulate([f]))
            continue
        p = np.asarray([verts[i] for i in f], dtype=np.float64)
        c = p - p.mean(axis=0)
        nrm = np.cross(c, np.roll(c, -1, axis=0)).sum(axis=0)
        ln = np.linalg.norm(nrm)
        if not ln > 0:
            tris.extend(meshfile.fan_triangulate([f]))
            continue
        nrm /= ln
        # Non-planar polygons (sheet hexagons) have no planar triangulation: they keep the fan
        # from vertex 0, the convention their reported volume uses.
        if np.abs(c @ nrm).max() > 1e-9 * max(np.abs(c).max(), 1e-300):
            tris.extend(meshfile.fan_triangulate([f]))
            continue
        u = np.cross(nrm, [1.0, 0.0, 0.0] if abs(nrm[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        v = np.cross(nrm, u)
        t = np.asarray(m3.triangulate([np.stack([c @ u, c @ v], axis=1)]))
        if t.shape != (len(f) - 2, 3):
            tris.extend(meshfile.fan_triangulate([f]))
            continue
        tris.extend((f[a], f[b], f[c_]) for a, b, c_ in t.tolist())
    return tris


def manifold3d_check(verts, tris):
    """Return (reasons, volume) from manifold3d."""
    import numpy as np
    import manifold3d as m3
    mesh_cls = getattr(m3, "Mesh64", None)
    dtype = np.float64
    if mesh_cls is None:  # older manifold3d: float32 only
        mesh_cls, dtype = m3.Mesh, np.float32
    mesh = mesh_cls(vert_properties=np.asarray(verts, dtype=dtype).reshape(-1, 3),
                    tri_verts=np.asarray(tris, dtype=np.uint32).reshape(-1, 3))
    man = m3.Manifold(mesh)
    status = man.status() if callable(man.status) else man.status
    if status != m3.Error.NoError:
        return ["manifold3d status %s" % getattr(status, "name", status)], None
    vol = man.volume() if callable(man.volume) else man.volume
    return [], float(vol)


def trimesh_check(verts, tris):
    import numpy as np
    import trimesh
    reasons = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        tm = trimesh.Trimesh(vertices=np.asarray(verts, dtype=np.float64).reshape(-1, 3),
                             faces=np.asarray(tris, dtype=np.int64).reshape(-1, 3),
                             process=False)
        if not tm.is_watertight:
            reasons.append("trimesh: not watertight")
        if not tm.is_winding_consistent:
            reasons.append("trimesh: winding not consistent")
        vol = float(tm.volume)
    return reasons, vol


# ------------------------------------------------------------------ per file

def split_name(path):
    """NAME-MODE-KIND.EXT -> (mode, kind) or (None, None)."""
    base = os.path.basename(path)
    for suf in (".ascii.stl", ".ascii.ply", ".stl", ".obj", ".ply", ".off"):
        if base.lower().endswith(suf):
            stem = base[:-len(suf)]
            break
    else:
        return None, None
    for kind in KINDS:
        for mode in MODES:
            if stem.endswith("-%s-%s" % (mode, kind)):
                return mode, kind
    return None, None


def _norm(s):
    return str(s).strip().lower().replace("_", "-")


def check_report(path, report, info, fmt, own_vol, own_area, ntris, expect=None):
    reasons = []

    def need(key):
        if key not in report:
            reasons.append("report lacks %r" % key)
            return False
        return True

    if need("euler") and info["euler"] is not None and report["euler"] != info["euler"]:
        reasons.append("euler V-E+F = %d-%d+%d = %d, report %r"
                       % (info["V"], info["E"], info["F"], info["euler"], report["euler"]))
    if fmt == "stl" or report.get("output_faces") == "triangles":
        if need("triangles") and report["triangles"] != ntris:
            reasons.append("%d triangles, report %r" % (ntris, report["triangles"]))
    else:
        if need("vertices") and report["vertices"] != info["V"]:
            reasons.append("%d vertices, report %r" % (info["V"], report["vertices"]))
        if need("faces") and report["faces"] != info["F"]:
            reasons.append("%d faces, report %r" % (info["F"], report["faces"]))
        if need("faces_by_sides"):
            mine = {str(k): v for k, v in info["sides"].items() if v}
            theirs = report["faces_by_sides"]
            if not isinstance(theirs, dict):
                reasons.append("report faces_by_sides is not an object")
            else:
                theirs = {str(k): v for k, v in theirs.items() if v}
                if mine != theirs:
                    reasons.append("faces_by_sides %s, report %s"
                                   % (json.dumps(mine, sort_keys=True),
                                      json.dumps(theirs, sort_keys=True)))
    for key in ("closed", "oriented", "manifold"):
        if need(key) and report[key] is not True:
            reasons.append("report %s=%r" % (key, report[key]))
    tol = VOL_TOL[fmt]
    if need("volume"):
        rv = report["volume"]
        if not isinstance(rv, (int, float)) or not math.isfinite(rv) or rv <= 0:
            reasons.append("report volume %r not positive" % (rv,))
        elif not rel_close(own_vol, rv, tol):
            reasons.append("own volume %.12g != report %.12g (tol %g)" % (own_vol, rv, tol))
    if need("area"):
        ra = report["area"]
        if not isinstance(ra, (int, float)) or not rel_close(own_area, ra, AREA_TOL[fmt]):
            reasons.append("own area %.9g != report %r (tol %g)" % (own_area, ra, AREA_TOL[fmt]))
    if expect is not None:
        euler, genus = expected_topology(expect)
        if "genus" in report and report["genus"] != genus:
            reasons.append("report genus %r, expected %d" % (report["genus"], genus))
        if "components" in report and report["components"] != 1:
            reasons.append("report components %r, expected 1" % (report["components"],))
        for key in ("mode", "kind", "closure"):
            if key in report and key in expect and _norm(report[key]) != _norm(expect[key]):
                reasons.append("report %s %r, manifest says %r" % (key, report[key], expect[key]))
    mode, kind = split_name(path)
    if mode is not None:
        if "mode" in report and _norm(report["mode"]) != mode:
            reasons.append("report mode %r, file name says %s" % (report["mode"], mode))
        if "kind" in report and _norm(report["kind"]) != kind:
            reasons.append("report kind %r, file name says %s" % (report["kind"], kind))
    return reasons


def check_mesh_data(verts, faces, fmt="obj", report=None, path="mesh", external=True,
                    expect=None):
    """All checks on parsed data. Returns a list of failure reasons (empty = PASS).
    expect: the output's manifest (mode, closure); None skips the per-output expectations."""
    reasons, info = topology(verts, faces)
    if any("out-of-range" in r or "no faces" in r for r in reasons):
        return reasons
    if expect is not None:
        reasons += expectation_check(verts, faces, info, expect)
    tris = meshfile.fan_triangulate(faces)
    own_vol = meshfile.signed_volume(verts, faces)
    own_area = meshfile.area(verts, faces)
    if not own_vol > 0:
        reasons.append("signed volume %.9g <= 0 (inside-out or open)" % own_vol)
    tol = VOL_TOL[fmt]
    if external:
        r, mvol = manifold3d_check(verts, manifold3d_triangles(verts, faces))
        reasons += r
        if mvol is not None:
            if not mvol > 0:
                reasons.append("manifold3d volume %.9g <= 0" % mvol)
            if report is not None and isinstance(report.get("volume"), (int, float)) \
                    and not rel_close(mvol, report["volume"], tol):
                reasons.append("manifold3d volume %.12g != report %.12g"
                               % (mvol, report["volume"]))
        r, tvol = trimesh_check(verts, tris)
        reasons += r
        if not tvol > 0:
            reasons.append("trimesh volume %.9g <= 0" % tvol)
        elif report is not None and isinstance(report.get("volume"), (int, float)) \
                and not rel_close(tvol, report["volume"], tol):
            reasons.append("trimesh volume %.12g != report %.12g" % (tvol, report["volume"]))
    if report is not None:
        reasons += check_report(path, report, info, fmt, own_vol, own_area, len(tris), expect)
    return reasons


def check_file(path, external=True):
    """Parse PATH and its PATH.report.json; return a list of failure reasons."""
    rpath = path + ".report.json"
    try:
        with open(rpath) as fh:
            report = json.load(fh)
            report = meshfile.report_for_file(path, report)
    except FileNotFoundError:
        return ["no report %s" % os.path.basename(rpath)]
    except ValueError as e:
        return ["report is not valid JSON: %s" % e]
    if not isinstance(report, dict):
        return ["report is not a JSON object"]
    try:
        with open(path + ".expect.json") as fh:
            expect = json.load(fh)
    except FileNotFoundError:
        return ["no manifest %s.expect.json (what the output must be: mode, closure)"
                % os.path.basename(path)]
    except ValueError as e:
        return ["manifest is not valid JSON: %s" % e]
    if not isinstance(expect, dict) or expect.get("mode") not in MODES \
            or expect.get("closure") not in ("full", "sector"):
        return ["manifest lacks mode (object/scene) or closure (full/sector): %r" % (expect,)]
    fmt = meshfile.mesh_kind(path)
    try:
        verts, faces = meshfile.read_mesh(path)
    except (meshfile.MeshFormatError, ValueError, IndexError, OSError) as e:
        return ["parse error: %s" % e]
    return check_mesh_data(verts, faces, fmt, report, path, external, expect)


def find_mesh_files(d):
    return sorted(os.path.join(d, f) for f in os.listdir(d)
                  if f.lower().endswith(MESH_SUFFIXES)
                  and os.path.isfile(os.path.join(d, f)))


def orphan_reports(d):
    out = []
    for f in sorted(os.listdir(d)):
        if f.endswith(".report.json"):
            mesh = os.path.join(d, f[:-len(".report.json")])
            if mesh.lower().endswith(MESH_SUFFIXES) and not os.path.exists(mesh):
                out.append(mesh)
    return out


def _job(path):
    try:
        return path, check_file(path)
    except Exception as e:  # a crash in a checker is a failure, not a pass
        return path, ["checker crashed: %s: %s" % (type(e).__name__, e)]


def _guarded(job, path):
    """job(path), with a crash (of the job itself, e.g. a broken custom checker) counted as a
    failure of that file rather than ending the run without a summary."""
    try:
        return job(path)
    except Exception as e:
        return path, ["checker crashed: %s: %s" % (type(e).__name__, e)]


def run_dir(d, label="check_mesh", job=_job):
    files = find_mesh_files(d) if os.path.isdir(d) else []
    results = {}
    for m in orphan_reports(d) if os.path.isdir(d) else []:
        results[m] = ["report without mesh file"]
    if files:
        jobs = int(os.environ.get("ORGMESH_VERIFY_JOBS", "0")) or (os.cpu_count() or 1)
        jobs = max(1, min(jobs, len(files)))
        by_size = sorted(files, key=lambda p: -os.path.getsize(p))
        if jobs > 1:
            from concurrent.futures import ProcessPoolExecutor
            from functools import partial
            with ProcessPoolExecutor(max_workers=jobs) as ex:
                for path, reasons in ex.map(partial(_guarded, job), by_size):
                    results[path] = reasons
        else:
            for path in by_size:
                results[path] = _guarded(job, path)[1]
    passed = failed = 0
    if not files:
        print("FAIL %s: no mesh files (*.stl, *.obj, *.ply, *.off)" % d)
        failed += 1
    for path in sorted(results):
        reasons = results[path]
        name = os.path.basename(path)
        if reasons:
            failed += 1
            print("FAIL %s: %s" % (name, "; ".join(reasons)))
        else:
            passed += 1
            print("PASS %s" % name)
    print("%s: %d passed, %d failed" % (label, passed, failed))
    return failed == 0


def main(argv):
    if len(argv) != 2:
        print("usage: check_mesh.py DIR", file=sys.stderr)
        return 2
    return 0 if run_dir(argv[1]) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
