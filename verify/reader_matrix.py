#!/usr/bin/env python3
"""reader_matrix.py [DIR] [--write-doc] -- open our outputs with the readers people use.

For every fixture output in DIR (default target/verify-out, written by verify/run-matrix: each
format stl, ascii.stl, obj, ply, ascii.ply, off x each kind x object and scene, plus the cap,
mixed and watermark variants), six third-party readers load the file -- trimesh, Open3D, meshio,
VTK, pymeshlab (the verify venv) and FreeCAD (Debian's /usr/bin/python3) -- and each reading is
compared with the output's report (FILE.report.json):

  * the signed volume of what the reader returns (its triangles, or its polygons fanned from
    vertex 0 where it keeps polygons) equals the report's volume (`triangulated_volume` for STL,
    which holds the triangulated mesh), to the tolerances below;
  * FreeCAD's own `Mesh.Volume` (unsigned, float32) is within its looser bound too;
  * the count: readers that keep polygons (meshio, VTK) return the report's faces_by_sides;
    readers that triangulate return sum((sides - 2) x count) triangles (STL: `triangles`).

A (reader, output) that cannot work is predicted by one rule in EXPECTED_FAILURES, each a
documented limitation of that reader (its cause read in the reader's source, or measured). The
prediction is checked both ways: a failure no rule predicts, and a predicted failure that passes
(a stale rule), are failures. Each reader runs in its own worker process (one per reader, so a
crash in a C++ reader costs that file only: the worker is restarted after it).

Prints one line per unexpected result, the expected failures per rule, and
`reader_matrix: N passed, M failed` (N: readings that agree with the report; M: unexpected
results, plus 1 if DIR has no fixture outputs). --write-doc also rewrites the `## Reader matrix`
section of docs/RELIABILITY.md (between the reader-matrix markers) from this run.

The top level uses the standard library only: `--worker freecad` runs under /usr/bin/python3.
"""

import json
import math
import os
import struct
import subprocess
import sys
import tempfile
import threading
from collections import Counter, defaultdict

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import meshfile  # noqa: E402

FREECAD_PYTHON = "/usr/bin/python3"
FREECAD_LIB = "/usr/lib/freecad-python3/lib"
READERS = ("trimesh", "open3d", "meshio", "vtk", "pymeshlab", "freecad")
# Readers that return polygons as they are in the file; the others triangulate on load.
KEEP_POLYGONS = ("meshio", "vtk")
FORMATS = ("stl", "ascii.stl", "obj", "ply", "ascii.ply", "off")
DOC = os.path.join(ROOT, "docs", "RELIABILITY.md")
DOC_START = "<!-- reader-matrix:start -->"
DOC_END = "<!-- reader-matrix:end -->"

# ------------------------------------------------------------------ tolerances
# Relative volume tolerance by what the reading passes through. Our polygon formats store
# doubles exactly (shortest round-trip text, binary double), so a double reader agrees to
# rounding. Float32 on the way -- STL itself, and readers that keep float points: VTK's PLY
# reader, Open3D's OFF parser and its OBJ reader (assimp), FreeCAD everywhere -- moves each
# coordinate by up to 6e-8 relative, 1e-6 allowed (DESIGN-NOTES: "volumes from an STL agree with
# the f64 report only to ~1e-6"). The largest errors measured go into the doc (--write-doc).
REL_TOL_DOUBLE = 1e-9
REL_TOL_FLOAT32 = 1e-6
FLOAT32_READINGS = {("vtk", "ply"), ("vtk", "ascii.ply"), ("open3d", "off"), ("open3d", "obj")}
# FreeCAD's `Mesh.Volume` is unsigned and accumulated in float32: measured <= 4e-5 relative on
# the fixture outputs (-3.2e-3 on the 643k-triangle Fran scene, which this matrix does not read:
# DESIGN-NOTES). The signed volume from FreeCAD's own points is held to REL_TOL_FLOAT32.
FREECAD_VOLUME_TOL = 1e-3
# Readers that triangulate polygons their own way (Open3D's ear clipping, MeshLab's quad split,
# FreeCAD) may split a non-planar polygon (sheet quads and hexagons) along other diagonals than the
# report's fan from vertex 0. No triangulation is the true one, so for these readers the worker
# maps every triangle it got back onto the file's polygons (`triangulation_check`): each triangle
# must lie in one polygon with that polygon's orientation, each polygon of n sides must get n - 2
# of them, and the reader's volume must equal the report's plus the exact volume change of its
# triangulation (computed in double from the file's coordinates), to the tolerances above.
RETRIANGULATE = ("open3d", "pymeshlab", "freecad")


def rel_tol(reader, fmt):
    if fmt.endswith("stl") or reader == "freecad" or (reader, fmt) in FLOAT32_READINGS:
        return REL_TOL_FLOAT32
    return REL_TOL_DOUBLE


# ------------------------------------------------------------------ expected failures

def _sizes(info):
    return set(info["sides"])


def _open3d_no_ear(info):
    return info["open3d_no_ear"]


def _glu_fan_reversed(info):
    return info.get("glu_fan_reversed", False)


# Each rule: id, reader, formats, predicate on the output (its own parse), the reason.
EXPECTED_FAILURES = [
    {
        "id": "trimesh-ply-mixed",
        "reader": "trimesh", "formats": ("ply",),
        "when": lambda i: len(_sizes(i)) > 1,
        "what": "binary PLY whose faces do not all have the same number of sides",
        "reason": "trimesh 5.2 `exchange/ply.py` `_ply_binary` reads the list length of the first "
                  "face only and reads every face with it (`populate_listsize`), then refuses the "
                  "file: 'PLY is unexpected length!'. Faces of mixed sizes (sheet quads with fan-cap "
                  "triangles, hexagons with border triangles) cannot be stored otherwise in one "
                  "`face` element, and the triangulated STL/OBJ/OFF or the ASCII PLY of the same "
                  "mesh load correctly.",
    },
    {
        "id": "trimesh-off-ngon",
        "reader": "trimesh", "formats": ("off",),
        "when": lambda i: max(_sizes(i)) >= 5,
        "what": "OFF with faces of 5 or more sides",
        "reason": "trimesh 5.2 `exchange/off.py` keeps the face indices as strings; "
                  "`triangulate_quads` converts triangles and quads to integers but fans larger "
                  "polygons with `util.triangle_fans_to_faces` on the strings: TypeError under "
                  "numpy 2 ('The out kwarg is necessary ...'). The same polygons load from OBJ "
                  "and ASCII PLY.",
    },
    {
        "id": "meshio-off-coff",
        "reader": "meshio", "formats": ("off",),
        "when": lambda i: i["colors"],
        "what": "COFF (vertex colours, `--rgb`)",
        "reason": "meshio 5.3 `off/_off.py` requires the first line to be exactly `OFF`: 'Expected "
                  "the first line to be `OFF`'. COFF is how OFF carries vertex colours.",
    },
    {
        "id": "meshio-obj-colours",
        "reader": "meshio", "formats": ("obj",),
        "when": lambda i: i["colors"],
        "what": "OBJ with vertex colours (`v x y z r g b`, `--rgb`)",
        "reason": "meshio 5.3 `obj/_obj.py` takes every number of a `v` line as a coordinate: the "
                  "points come back 6-dimensional (x y z r g b), so no 3-D mesh is read. MeshLab, "
                  "trimesh, Open3D, VTK and FreeCAD read the same file as a 3-D mesh.",
    },
    {
        "id": "meshio-off-polygons",
        "reader": "meshio", "formats": ("off",),
        "when": lambda i: _sizes(i) != {3},
        "what": "OFF with any face that is not a triangle",
        "reason": "meshio 5.3 `off/_off.py` reads 4 integers per face and refuses anything else: "
                  "'Can only read triangular faces' (and then exits the process: it calls "
                  "sys.exit after a failed read).",
    },
    {
        "id": "open3d-obj-polygons",
        "reader": "open3d", "formats": ("obj",),
        "when": lambda i: _sizes(i) != {3},
        "what": "OBJ with any face that is not a triangle",
        "reason": "Open3D 0.20 reads OBJ through assimp, which splits a mesh by primitive type; "
                  "Open3D keeps only the parts made of triangles ('Skipping non-triangle "
                  "primitive geometry of type: 8') and drops every quad and polygon, also with "
                  "enable_post_processing=True (assimp's triangulated parts come flagged as type "
                  "20 and are skipped as well).",
    },
    {
        "id": "open3d-earclip-xy",
        "reader": "open3d", "formats": ("ply", "ascii.ply", "off"),
        "when": _open3d_no_ear,
        "what": "PLY/OFF with a polygon that Open3D's ear clipping cannot split",
        "reason": "Open3D 0.20 splits every polygon of a PLY or OFF with "
                  "`AddTrianglesByEarClipping`, whose 'no other vertex inside the ear' test "
                  "projects onto the XY plane whatever the polygon's normal. Faces parallel to "
                  "the z axis, or nearly -- scene-mode walls at the cut-off radius, sector side "
                  "walls, steep sheet faces -- project to slivers or segments, some are left "
                  "with no ear, and Open3D stops reading there ('A polygon in the mesh could not "
                  "be decomposed into triangles'). Which files fail is predicted by replaying "
                  "that test on our own parse (`open3d_ear_clipping_fails`; OFF coordinates "
                  "rounded to float as Open3D parses them).",
    },
    {
        "id": "vtk-off-coff",
        "reader": "vtk", "formats": ("off",),
        "when": lambda i: i["colors"],
        "what": "COFF (vertex colours, `--rgb`)",
        "reason": "VTK 9.7's `vtkOFFReader` accepts only files that begin with `OFF\\n`: 'File does "
                  "not seem to be a valid OFF file'.",
    },
    {
        "id": "vtk-off-100",
        "reader": "vtk", "formats": ("off",),
        "when": lambda i: max(_sizes(i)) > 100,
        "what": "OFF with a face of more than 100 sides (`--cap polygon` on 100+ columns)",
        "reason": "VTK 9.7's `vtkOFFReader` refuses the whole file: 'Face point count ... exceeds "
                  "maximum allowed count of 100'. Fan caps (the default) have triangles only.",
    },
    {
        "id": "pymeshlab-obj-glu-fan",
        "reader": "pymeshlab", "formats": ("obj",),
        "when": _glu_fan_reversed,
        "what": "OBJ with a polygon of 5 or more sides whose fan from its first vertex the GLU "
                "tessellator finds consistently back-facing",
        "reason": "MeshLab's OBJ importer (vcglib `import_obj.h`) tessellates polygons of 5 or more "
                  "sides with the GLU tessellator. Its fast path (libtess `render.c`, "
                  "`__gl_renderCache`) builds a normal from the fan triangles of the first vertex, "
                  "flipping the contribution of each triangle that faces away from the sum so far, "
                  "and emits the fan in reverse when every fan triangle then faces away from that "
                  "normal: on a strongly non-planar polygon (a `spiky-zeros` hexagon whose radii "
                  "jump 2.6-fold) its triangles run against the polygon. Predicted by replaying "
                  "that computation on the float32 coordinates MeshLab reads.",
    },
    {
        "id": "pymeshlab-off-ngon",
        "reader": "pymeshlab", "formats": ("off",),
        "when": lambda i: max(_sizes(i)) >= 5,
        "what": "OFF with faces of 5 or more sides",
        "reason": "MeshLab's OFF importer in pymeshlab 2025.7 splits a polygon of 5 or more sides "
                  "into triangles numbered by the corner's place in the polygon (0, 1, 2, ...) "
                  "rather than by its vertex index: every such polygon comes back as a fan over the "
                  "file's first vertices (measured on a hexagonal prism: both caps become triangles "
                  "of vertices 0-5). Triangles and quads (its BitQuad split) read correctly, and the "
                  "same polygons load from OBJ and PLY.",
    },
    {
        "id": "freecad-ply-polygons",
        "reader": "freecad", "formats": ("ply", "ascii.ply"),
        "when": lambda i: _sizes(i) != {3},
        "what": "PLY with any face that is not a triangle",
        "reason": "FreeCAD 0.20's PLY reader (`MeshIO.cpp` `LoadPLY`) keeps triangles only: ASCII "
                  "faces must match '3 i j k', and in binary a face whose count is not 3 is "
                  "skipped without reading its indices, so the rest of the face list is misread.",
    },
    {
        "id": "freecad-obj-ngon",
        "reader": "freecad", "formats": ("obj",),
        "when": lambda i: max(_sizes(i)) >= 5,
        "what": "OBJ with faces of 5 or more sides",
        "reason": "FreeCAD 0.20's OBJ reader takes triangles and quads and silently drops faces with "
                  "more vertices (DESIGN-NOTES).",
    },
]


def predicted_failure(reader, fmt, info):
    for rule in EXPECTED_FAILURES:
        if rule["reader"] == reader and fmt in rule["formats"] and rule["when"](info):
            return rule["id"]
    return None


# ------------------------------------------------------------------ our own view of a file

def _inside_xy(tri, x, y):
    """Open3D's IsPointInsidePolygon on a triangle: crossing test in the XY plane."""
    inside = False
    for i in range(3):
        vx0, vy0 = tri[i]
        vx1, vy1 = tri[(i + 1) % 3]
        if (vy0 <= y < vy1) or (vy1 <= y < vy0):
            if (vx1 - vx0) * (y - vy0) / (vy1 - vy0) + vx0 < x:
                inside = not inside
    return inside


def open3d_ear_clipping_fails(verts, face):
    """Replays Open3D 0.20's AddTrianglesByEarClipping (io/TriangleMeshIO.cpp) on one polygon:
    True when it finds no ear and gives up. Convexity is judged against the Newell normal, the
    ear test in XY only (the reader's behaviour, not a sound test)."""
    idx = list(face)
    n = len(idx)
    if n <= 3:
        return False
    nx = ny = nz = 0.0
    for i in range(n):
        a, b, c = verts[idx[i]], verts[idx[(i + 1) % n]], verts[idx[(i + 2) % n]]
        ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
        vx, vy, vz = c[0] - b[0], c[1] - b[1], c[2] - b[2]
        nx, ny, nz = nx + uy * vz - uz * vy, ny + uz * vx - ux * vz, nz + ux * vy - uy * vx
    while n > 3:
        found = False
        for i in range(1, n - 1):
            a, b, c = verts[idx[i - 1]], verts[idx[i]], verts[idx[i + 1]]
            ux, uy, uz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
            vx, vy, vz = c[0] - b[0], c[1] - b[1], c[2] - b[2]
            convex = nx * (uy * vz - uz * vy) + ny * (uz * vx - ux * vz) + nz * (ux * vy - uy * vx) > 0
            if not convex:
                continue
            tri = ((a[0], a[1]), (b[0], b[1]), (c[0], c[1]))
            if any(_inside_xy(tri, verts[idx[j]][0], verts[idx[j]][1])
                   for j in range(n) if j not in (i - 1, i, i + 1)):
                continue
            found = True
            del idx[i]
            n -= 1
            break
        if not found:
            return True
    return False


def has_vertex_colors(path, fmt):
    """Whether the file carries vertex colours (COFF, PLY red/green/blue, OBJ `v x y z r g b`)."""
    with open(path, "rb") as fh:
        head = fh.read(4096)
    if fmt == "off":
        return head.lstrip().startswith(b"COFF")
    if fmt.endswith("ply"):
        return b"property uchar red" in head.split(b"end_header")[0]
    if fmt == "obj":
        for line in head.splitlines():
            tok = line.split()
            if tok and tok[0] == b"v":
                return len(tok) >= 7
    return False


def _f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def glu_fan_reversed(verts, face):
    """True when libtess's fast path (`render.c`, `ComputeNormal` then `__gl_renderCache`)
    would emit this polygon's fan from its first vertex reversed: the normal is the sum of the
    fan triangles' normals, each flipped when it faces away from the sum so far, and the fan is
    reversed when every non-degenerate fan triangle faces away from the result. Coordinates
    are the float32 values MeshLab stores."""
    p = [[_f32(c) for c in verts[i]] for i in face]
    v0 = p[0]

    def fan():
        xc, yc, zc = (p[1][0] - v0[0], p[1][1] - v0[1], p[1][2] - v0[2])
        for vc in p[2:]:
            xp, yp, zp = xc, yc, zc
            xc, yc, zc = vc[0] - v0[0], vc[1] - v0[1], vc[2] - v0[2]
            yield (yp * zc - zp * yc, zp * xc - xp * zc, xp * yc - yp * xc)

    norm = [0.0, 0.0, 0.0]
    for n in fan():
        dot = n[0] * norm[0] + n[1] * norm[1] + n[2] * norm[2]
        sg = 1.0 if dot >= 0 else -1.0
        norm = [norm[k] + sg * n[k] for k in range(3)]
    sign = 0
    for n in fan():
        dot = n[0] * norm[0] + n[1] * norm[1] + n[2] * norm[2]
        if dot > 0:
            if sign < 0:
                return False
            sign = 1
        elif dot < 0:
            if sign > 0:
                return False
            sign = -1
    return sign < 0


def file_info(path, expect, report):
    fmt = expect["format"]
    verts, faces = meshfile.read_mesh(path)
    info = {"path": path, "fmt": fmt, "expect": expect, "report": report,
            "sides": Counter(len(f) for f in faces), "colors": has_vertex_colors(path, fmt)}
    if fmt.endswith("stl") or report.get("output_faces") == "triangles":
        info["open3d_no_ear"] = False
        info["glu_fan_reversed"] = False
        info["want_volume"] = report.get("triangulated_volume", report.get("volume"))
        info["want_sides"] = {3: report.get("triangles")}
        info["want_triangles"] = report.get("triangles")
    else:
        # Open3D parses OFF coordinates as float (FileOFF.cpp), PLY as double.
        v3d = [tuple(_f32(c) for c in p) for p in verts] if fmt == "off" else verts
        info["open3d_no_ear"] = fmt in ("ply", "ascii.ply", "off") and any(
            open3d_ear_clipping_fails(v3d, f) for f in faces if len(f) > 3)
        info["glu_fan_reversed"] = fmt == "obj" and any(glu_fan_reversed(verts, f) for f in faces if len(f) >= 5)
        info["want_volume"] = report.get("volume")
        fbs = report.get("faces_by_sides") or {}
        info["want_sides"] = {int(k): v for k, v in fbs.items() if v}
        info["want_triangles"] = sum((int(k) - 2) * v for k, v in fbs.items())
    return info


def judge(reader, info, res):
    """Reasons why this reading disagrees with the report (empty: it agrees)."""
    if not res.get("ok"):
        return [res.get("error") or "no result"]
    reasons = []
    want = info["want_volume"]
    if not isinstance(want, (int, float)) or not want > 0:
        return ["report volume %r not positive" % (want,)]
    tol = rel_tol(reader, info["fmt"]) * abs(want)
    delta = 0.0
    if "triangulation" in res:
        delta, errors = res["triangulation"]
        if errors:
            reasons.append("its triangles are no triangulation of the file's polygons: %s"
                           % "; ".join(errors))
            delta = 0.0
    vol = res.get("volume")
    if not isinstance(vol, (int, float)) or not math.isfinite(vol) \
            or abs(vol - (want + delta)) > tol:
        reasons.append("volume %r, report %.12g%s (tol %.3g)"
                       % (vol, want, " + %.6g for its triangulation" % delta if delta else "", tol))
    sides = {int(k): v for k, v in res.get("sides", {}).items() if v}
    if reader in KEEP_POLYGONS:
        if sides != info["want_sides"]:
            reasons.append("faces by sides %s, report %s" % (dict(sorted(sides.items())),
                                                             dict(sorted(info["want_sides"].items()))))
    else:
        got = sum(sides.values())
        if set(sides) - {3} or got != info["want_triangles"]:
            reasons.append("%s triangles, report %s" % (dict(sides) if set(sides) - {3} else got,
                                                        info["want_triangles"]))
    if reader == "freecad":
        own = res.get("own_volume")
        if not isinstance(own, (int, float)) or abs(own - want) > FREECAD_VOLUME_TOL * want:
            reasons.append("FreeCAD Mesh.Volume %r, report %.9g (tol %g)"
                           % (own, want, FREECAD_VOLUME_TOL))
    return reasons


# ------------------------------------------------------------------ workers (one per reader)

def _tri_volume6(p, q, r):
    return (p[0] * (q[1] * r[2] - q[2] * r[1]) + p[1] * (q[2] * r[0] - q[0] * r[2])
            + p[2] * (q[0] * r[1] - q[1] * r[0]))


def triangulation_check(verts, faces, rverts, rtris, float32, max_errors=3):
    """Maps a reader's triangles onto the file's polygons (verts, faces: our own parse).
    Returns (delta, errors): delta = volume of the reader's triangles minus the fan volume, both
    from the file's double coordinates; errors say where the triangles are no oriented
    triangulation of the polygons (vertex not in the file, triangle in no polygon or against its
    orientation, a polygon of n sides not split into n - 2 triangles)."""
    key = (lambda p: (_f32(p[0]), _f32(p[1]), _f32(p[2]))) if float32 else \
        (lambda p: (float(p[0]), float(p[1]), float(p[2])))
    errors = []
    at = {}
    for i, p in enumerate(verts):
        k = key(p)
        at[k] = -1 if k in at else i
    remap = []
    for p in rverts:
        i = at.get(key(p))
        if i is None or i < 0:
            errors.append("reader vertex %r is %s" % (tuple(p), "no vertex of the file" if i is None
                                                      else "ambiguous (file vertices share it)"))
            return 0.0, errors
        remap.append(i)
    faces_of = defaultdict(list)
    for fi, f in enumerate(faces):
        for v in f:
            faces_of[v].append(fi)
    count = [0] * len(faces)
    terms = []
    bad = 0
    for t in rtris:
        a, b, c = (remap[int(x)] for x in t)
        cand = set(faces_of[a]) & set(faces_of[b]) & set(faces_of[c])
        fi = next(iter(cand)) if len(cand) == 1 else None
        if fi is None:
            bad += 1
            if len(errors) < max_errors:
                errors.append("triangle %s lies in %d polygons" % ((a, b, c), len(cand)))
            continue
        f = faces[fi]
        n = len(f)
        pa, pb, pc = f.index(a), f.index(b), f.index(c)
        if not (pb - pa) % n < (pc - pa) % n:
            bad += 1
            if len(errors) < max_errors:
                errors.append("triangle %s runs against polygon %d" % ((a, b, c), fi))
        count[fi] += 1
        terms.append(_tri_volume6(verts[a], verts[b], verts[c]))
    split_wrong = [fi for fi, f in enumerate(faces) if count[fi] != len(f) - 2]
    if split_wrong:
        errors.append("%d polygons not split into n - 2 triangles (first: %d, %d sides, %d "
                      "triangles)" % (len(split_wrong), split_wrong[0], len(faces[split_wrong[0]]),
                                      count[split_wrong[0]]))
    if bad > max_errors:
        errors.append("%d bad triangles in all" % bad)
    fan = [_tri_volume6(verts[f[0]], verts[f[i]], verts[f[i + 1]])
           for f in faces for i in range(1, len(f) - 1)]
    return (math.fsum(terms) - math.fsum(fan)) / 6.0, errors


def _fan(polys):
    for f in polys:
        for i in range(1, len(f) - 1):
            yield f[0], f[i], f[i + 1]


def _np_volume(verts, tris):
    import numpy as np
    v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    t = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if len(t) == 0:
        return 0.0
    if t.min() < 0 or t.max() >= len(v):
        raise ValueError("triangle index out of range")
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _base_format(path):
    return meshfile.mesh_kind(path)


def read_trimesh(path):
    import trimesh
    m = trimesh.load(path, file_type=_base_format(path), process=False, force="mesh")
    return {"volume": _np_volume(m.vertices, m.faces), "sides": {3: len(m.faces)}}


def read_open3d(path):
    import numpy as np
    import open3d as o3d
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    m = o3d.io.read_triangle_mesh(path)
    t = np.asarray(m.triangles)
    v = np.asarray(m.vertices)
    return {"volume": _np_volume(v, t), "sides": {3: len(t)}, "verts": v.tolist(),
            "tris": t.tolist(), "float32": _base_format(path) in ("off", "obj")}


def read_meshio(path):
    import meshio
    try:
        m = meshio.read(path, file_format=_base_format(path))
    except SystemExit:  # meshio prints the error and calls sys.exit after a failed read
        raise RuntimeError("meshio: read failed (sys.exit)")
    polys = [list(map(int, row)) for cb in m.cells for row in cb.data]
    return {"volume": _np_volume(m.points, list(_fan(polys))),
            "sides": Counter(len(p) for p in polys)}


def read_vtk(path):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOGeometry import vtkOBJReader, vtkOFFReader, vtkSTLReader
    from vtkmodules.vtkIOPLY import vtkPLYReader
    cls = {"stl": vtkSTLReader, "obj": vtkOBJReader, "ply": vtkPLYReader, "off": vtkOFFReader}
    r = cls[_base_format(path)]()
    r.SetFileName(path)
    r.Update()
    pd = r.GetOutput()
    if pd is None or pd.GetPoints() is None:
        raise RuntimeError("VTK read no points")
    verts = vtk_to_numpy(pd.GetPoints().GetData())
    cells = pd.GetPolys()
    off = vtk_to_numpy(cells.GetOffsetsArray()).tolist()
    con = vtk_to_numpy(cells.GetConnectivityArray()).tolist()
    polys = [con[off[k]:off[k + 1]] for k in range(len(off) - 1)]
    extra = pd.GetNumberOfStrips() + pd.GetNumberOfLines() + pd.GetNumberOfVerts()
    if extra:
        raise RuntimeError("VTK read %d strips/lines/verts besides polygons" % extra)
    return {"volume": _np_volume(verts, list(_fan(polys))), "sides": Counter(len(p) for p in polys)}


def read_pymeshlab(path):
    import pymeshlab
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(path)
    m = ms.current_mesh()
    f = m.face_matrix()
    v = m.vertex_matrix()
    return {"volume": _np_volume(v, f), "sides": {3: len(f)}, "verts": v.tolist(),
            "tris": f.tolist(), "float32": False}


def read_freecad(path):
    """FreeCAD's own reader (Mesh.Mesh(path)): signed volume in double from its (float32)
    points, and its own unsigned Volume."""
    if FREECAD_LIB not in sys.path:
        sys.path.append(FREECAD_LIB)
    import FreeCAD  # noqa: F401  (before Mesh)
    import Mesh
    m = Mesh.Mesh(path)
    pts, facets = m.Topology
    verts = [(p.x, p.y, p.z) for p in pts]
    try:
        import numpy as np  # Debian's python3-numpy comes with FreeCAD; fall back without it
    except ImportError:
        np = None
    if np is not None and facets:
        v = np.array(verts, dtype=np.float64)
        t = np.array(facets, dtype=np.int64).reshape(-1, 3)
        a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
        signed = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    else:
        terms = []
        for i, j, k in facets:
            p, q, r = pts[i], pts[j], pts[k]
            terms.append(p.x * (q.y * r.z - q.z * r.y) + p.y * (q.z * r.x - q.x * r.z)
                         + p.z * (q.x * r.y - q.y * r.x))
        signed = math.fsum(terms) / 6.0
    return {"volume": signed, "sides": {3: len(facets)}, "own_volume": float(m.Volume),
            "verts": verts, "tris": [tuple(f) for f in facets], "float32": True}


READ = {"trimesh": read_trimesh, "open3d": read_open3d, "meshio": read_meshio,
        "vtk": read_vtk, "pymeshlab": read_pymeshlab, "freecad": read_freecad}


def worker(reader, results_path):
    """Reads paths from stdin; appends {"begin": path} before and the result after each."""
    import warnings
    warnings.simplefilter("ignore")
    with open(results_path, "a") as out:
        for line in sys.stdin:
            path = line.rstrip("\n")
            if not path:
                continue
            out.write(json.dumps({"begin": path}) + "\n")
            out.flush()
            try:
                got = READ[reader](path)
                res = {"path": path, "ok": True, "volume": float(got["volume"]),
                       "sides": {str(k): int(v) for k, v in got["sides"].items()}}
                if "own_volume" in got:
                    res["own_volume"] = got["own_volume"]
                if reader in RETRIANGULATE and not path.endswith(".stl"):
                    verts, faces = meshfile.read_mesh(path)
                    if any(len(f) > 3 for f in faces):
                        res["triangulation"] = triangulation_check(
                            verts, faces, got["verts"], got["tris"], got["float32"])
            except BaseException as e:  # noqa: B036 -- a reader that exits is a failed read
                res = {"path": path, "ok": False, "error": "%s: %s" % (type(e).__name__, str(e)[:300])}
            out.write(json.dumps(res) + "\n")
            out.flush()
    return 0


# A worker that writes nothing for this long is stuck on its current file: it is killed and
# that file fails (the largest fixture output takes a reader well under 5 s).
STALL_SECONDS = 300


def _run_worker(py, reader, todo, rpath):
    """Runs one worker over todo; returns (exit status or None if killed, stderr tail)."""
    import time
    with tempfile.TemporaryFile("w+") as inp, tempfile.TemporaryFile("w+") as err:
        inp.write("".join(t + "\n" for t in todo))
        inp.seek(0)
        p = subprocess.Popen([py, os.path.abspath(__file__), "--worker", reader, rpath],
                             stdin=inp, stdout=subprocess.DEVNULL, stderr=err, text=True)
        size, since = -1, time.monotonic()
        while True:
            try:
                rc = p.wait(timeout=1.0)
                break
            except subprocess.TimeoutExpired:
                now = os.path.getsize(rpath)
                if now != size:
                    size, since = now, time.monotonic()
                elif time.monotonic() - since > STALL_SECONDS:
                    p.kill()
                    p.wait()
                    rc = None
                    break
        err.seek(0)
        return rc, err.read().strip()[-300:]


def run_reader(reader, paths):
    """{path: result} for one reader; a worker that dies or stalls costs the file it was
    reading, and a new worker goes on with the rest."""
    py = FREECAD_PYTHON if reader == "freecad" else sys.executable
    results = {}
    todo = list(paths)
    while todo:
        with tempfile.NamedTemporaryFile("w+", suffix=".jsonl", delete=False) as fh:
            rpath = fh.name
        try:
            rc, err = _run_worker(py, reader, todo, rpath)
            begun = None
            with open(rpath) as fh:
                for line in fh:
                    try:
                        rec = json.loads(line)
                    except ValueError:
                        continue
                    if "begin" in rec:
                        begun = rec["begin"]
                    else:
                        results[rec["path"]] = rec
                        begun = None
        finally:
            os.unlink(rpath)
        why = "stalled for %d s (killed)" % STALL_SECONDS if rc is None else "exit %d" % rc
        if begun is not None:
            results[begun] = {"path": begun, "ok": False,
                              "error": "reader process died (%s): %s" % (why, err)}
        left = [t for t in todo if t not in results]
        if len(left) == len(todo):  # no progress at all: the worker cannot start
            for t in left:
                results[t] = {"path": t, "ok": False, "error": "worker failed (%s): %s" % (why, err)}
            left = []
        todo = left
    return results


# ------------------------------------------------------------------ the matrix

def kind_label(expect):
    label = expect["kind"]
    args = expect.get("args", "")
    notes = []
    if "--faces polygons" in args or ("--watermark" in args and "--faces triangles" not in args):
        notes.append("polygons")
    if expect.get("cap") == "polygon":
        notes.append("--cap polygon")
    if "--watermark" in args:
        notes.append("--watermark")
    if notes:
        label += " (%s)" % ", ".join(notes)
    return label


def collect(d):
    """Fixture outputs in d with their manifest and report: [(path, expect, report)]."""
    out = []
    for name in sorted(os.listdir(d)):
        if not name.endswith(".expect.json"):
            continue
        path = os.path.join(d, name[:-len(".expect.json")])
        try:
            with open(path + ".expect.json") as fh:
                expect = json.load(fh)
            with open(path + ".report.json") as fh:
                report = json.load(fh)
        except (OSError, ValueError):
            out.append((path, None, None))
            continue
        if expect.get("fixture") is True and expect.get("format") in FORMATS:
            out.append((path, expect, report))
    return out


def run(d, jobs):
    files = collect(d)
    problems = []
    paths = sorted(p for p, e, r in files if e is not None)
    for path, expect, report in files:
        if expect is None:
            problems.append("%s: manifest or report missing or not JSON" % os.path.basename(path))
    # The readers run in their own processes (at most `jobs` at a time) while this one parses.
    results = {}
    sem = threading.Semaphore(max(1, jobs))

    def one(reader):
        with sem:
            results[reader] = run_reader(reader, paths)

    threads = [threading.Thread(target=one, args=(r,)) for r in READERS]
    for t in threads:
        t.start()
    infos = {}
    for path, expect, report in files:
        if expect is None:
            continue
        try:
            infos[path] = file_info(path, expect, report)
        except (meshfile.MeshFormatError, ValueError, IndexError, OSError) as e:
            problems.append("%s: own parse failed: %s" % (os.path.basename(path), e))
    for t in threads:
        t.join()
    paths = sorted(infos)

    cells = []
    for path in paths:
        info = infos[path]
        want = info["want_volume"]
        for reader in READERS:
            res = results[reader].get(path, {"ok": False, "error": "no result"})
            reasons = judge(reader, info, res)
            rule = predicted_failure(reader, info["fmt"], info)
            if rule and reasons:
                outcome, note = "xfail", rule
            elif rule:
                outcome, note = "xpass", rule
            elif reasons:
                outcome, note = "fail", "; ".join(reasons)
            else:
                outcome, note = "pass", ""
            tri = res.get("triangulation")
            ok_tri = bool(tri) and not tri[1]
            delta = tri[0] if ok_tri else 0.0
            err = own_err = None
            if res.get("ok") and isinstance(res.get("volume"), (int, float)) and want:
                err = abs(res["volume"] - (want + delta)) / abs(want)
                if isinstance(res.get("own_volume"), (int, float)):
                    own_err = abs(res["own_volume"] - want) / abs(want)
            cells.append({"reader": reader, "fmt": info["fmt"], "kind": kind_label(info["expect"]),
                          "mode": info["expect"]["mode"], "outcome": outcome, "note": note,
                          "path": path, "scan": info["expect"]["scan"],
                          "delta": abs(delta) / abs(want) if want else 0.0, "err": err,
                          "own_err": own_err,
                          "float32": rel_tol(reader, info["fmt"]) == REL_TOL_FLOAT32})
    return cells, problems


KIND_ORDER = ("quad", "tri", "tri-alt", "hex", "trapezoid", "rhombus", "mixed")


def markdown(cells, versions):
    by = defaultdict(Counter)
    rules_used = Counter()
    kinds = sorted({c["kind"] for c in cells},
                   key=lambda k: (KIND_ORDER.index(k.split(" ")[0]) if k.split(" ")[0] in KIND_ORDER
                                  else len(KIND_ORDER), k))
    for c in cells:
        by[(c["fmt"], c["kind"], c["reader"])][(c["outcome"], c["note"] if c["outcome"] in
                                                ("xfail", "xpass") else "")] += 1
        if c["outcome"] == "xfail":
            rules_used[c["note"]] += 1
    short = {r["id"]: "X%d" % (i + 1) for i, r in enumerate(EXPECTED_FAILURES)}
    n = Counter(c["outcome"] for c in cells)
    moved = [c for c in cells if c["outcome"] == "pass" and c["delta"] > 0]
    if moved:
        top = max(moved, key=lambda c: c["delta"])
        max_delta = "%.2g relative, %s on %s" % (top["delta"], top["reader"],
                                                 os.path.basename(top["path"]))
    else:
        max_delta = "none"
    passing = [c for c in cells if c["outcome"] == "pass" and c["err"] is not None]

    def measured(pred, key="err"):
        vals = [c[key] for c in passing if pred(c) and c[key] is not None]
        return "%.1g" % max(vals) if vals else "none"

    m_double = measured(lambda c: not c["float32"])
    m_float = measured(lambda c: c["float32"])
    m_own = measured(lambda c: c["reader"] == "freecad", "own_err")
    lines = [DOC_START, "## Reader matrix", "",
             "Written by `verify/reader_matrix.py --write-doc` (the `reader-matrix` step of "
             "`verify/test-all` runs the same checks): every fixture output of `verify/run-matrix` "
             "(%d files from %d fixtures: object and scene x each kind x each format, plus the "
             "`--cap polygon`, mixed and `--watermark` variants) opened by each reader, and what "
             "it read compared with the output's report. **%d readings agree with the report, %d "
             "are documented expected failures, %d are unexpected** (failures or stale "
             "predictions)." % (len({c["path"] for c in cells}), len({c["scan"] for c in cells}),
                                n["pass"], n["xfail"], n["fail"] + n["xpass"]),
             "",
             "Readers: %s." % ", ".join("%s %s" % (r, versions.get(r, "?")) for r in READERS),
             "",
             "Each cell counts the readings over the fixtures and both modes: `ok N` agree with "
             "the report, `Xk N` are expected failures (rules below), `FAIL N` unexpected.",
             "",
             "| format | kind | " + " | ".join(READERS) + " |",
             "|---|---|" + "---|" * len(READERS)]
    for fmt in FORMATS:
        for kind in kinds:
            row = []
            for reader in READERS:
                cnt = by.get((fmt, kind, reader), Counter())
                parts = []
                ok = sum(v for (o, _), v in cnt.items() if o == "pass")
                if ok:
                    parts.append("ok %d" % ok)
                for (o, note), v in sorted(cnt.items()):
                    if o == "xfail":
                        parts.append("%s %d" % (short[note], v))
                    elif o == "xpass":
                        parts.append("FAIL %d (stale %s)" % (v, short[note]))
                    elif o == "fail":
                        parts.append("FAIL %d" % v)
                row.append(", ".join(parts))
            if any(row):
                lines.append("| %s | %s | %s |" % (fmt, kind, " | ".join(row)))
    lines += ["", "Expected failures (`EXPECTED_FAILURES` in the script). Each is predicted from "
              "the file itself and checked both ways: a predicted failure that reads correctly "
              "fails the matrix, so a reader that gets fixed shows up.", ""]
    for r in EXPECTED_FAILURES:
        lines.append("- **%s** `%s` -- %s, %s (%d readings): %s" % (
            short[r["id"]], r["id"], r["reader"], r["what"], rules_used[r["id"]], r["reason"]))
    lines += ["", "What is compared, and the tolerances (relative to the report volume):", "",
              "- the signed volume of what the reader returns (its triangles, or its polygons "
              "fanned from vertex 0 where it keeps polygons) against the report's `volume` "
              "(`triangulated_volume` for STL, which holds the triangulated mesh);",
              "- polygon formats read in double: %g (our OBJ/PLY/OFF store doubles exactly; "
              "largest error measured in this run: %s);" % (REL_TOL_DOUBLE, m_double),
              "- float32 on the way (STL itself; VTK's PLY reader, Open3D's OFF parser and its "
              "assimp OBJ reader, and FreeCAD keep float points): %g (measured: %s; "
              "DESIGN-NOTES: ~1e-6 for STL);" % (REL_TOL_FLOAT32, m_float),
              "- FreeCAD's own `Mesh.Volume` (unsigned, accumulated in float32) as well: %g "
              "(measured: %s; the 643k-triangle Fran scene solid, not in this matrix, reaches "
              "3.2e-3: DESIGN-NOTES); the signed volume from FreeCAD's points is held to the "
              "float32 bound;" % (FREECAD_VOLUME_TOL, m_own),
              "- readers that triangulate polygons their own way (%s) may split a non-planar "
              "sheet quad or hexagon along other diagonals than the report's fan from vertex 0: "
              "their triangles are mapped back onto the file's polygons (each must lie in one "
              "polygon with its orientation, n - 2 per polygon) and the reader's volume must "
              "equal the report's plus the exact volume change of its triangulation (largest "
              "change among the passing readings: %s);" % (", ".join(RETRIANGULATE), max_delta),
              "- counts: meshio and VTK keep polygons and must return the report's "
              "`faces_by_sides`; the others triangulate and must return sum((sides - 2) x count) "
              "triangles (STL: `triangles`).",
              DOC_END]
    return "\n".join(lines) + "\n"


def write_doc(text):
    os.makedirs(os.path.dirname(DOC), exist_ok=True)
    old = open(DOC).read() if os.path.exists(DOC) else ""
    if DOC_START in old and DOC_END in old:
        a = old.index(DOC_START)
        b = old.index(DOC_END) + len(DOC_END)
        new = old[:a] + text.rstrip("\n") + old[b:]
    elif old:
        new = old.rstrip("\n") + "\n\n" + text
    else:
        new = text
    with open(DOC, "w") as fh:
        fh.write(new)


def versions():
    out = {}
    try:
        from importlib import metadata
        for r, dist in (("trimesh", "trimesh"), ("open3d", "open3d-cpu"), ("meshio", "meshio"),
                        ("vtk", "vtk"), ("pymeshlab", "pymeshlab")):
            try:
                out[r] = metadata.version(dist)
            except metadata.PackageNotFoundError:
                out[r] = "?"
    except ImportError:
        pass
    try:
        v = subprocess.run([FREECAD_PYTHON, "-c", "import sys; sys.path.append(%r); import FreeCAD; "
                            "print('.'.join(FreeCAD.Version()[:3]))" % FREECAD_LIB],
                           capture_output=True, text=True, timeout=120).stdout.strip()
        out["freecad"] = v.splitlines()[-1] if v else "?"
    except (OSError, subprocess.SubprocessError):
        out["freecad"] = "?"
    return out


def main(argv):
    if len(argv) >= 2 and argv[1] == "--worker":
        return worker(argv[2], argv[3])
    args = [a for a in argv[1:] if not a.startswith("--")]
    flags = [a for a in argv[1:] if a.startswith("--")]
    unknown = [f for f in flags if f != "--write-doc"]
    if unknown or len(args) > 1:
        print("usage: reader_matrix.py [DIR] [--write-doc]", file=sys.stderr)
        return 2
    d = args[0] if args else os.path.join(ROOT, "target", "verify-out")
    jobs = int(os.environ.get("ORGMESH_VERIFY_JOBS", "0")) or (os.cpu_count() or 1)
    cells, problems = run(d, jobs) if os.path.isdir(d) else ([], ["%s: no such directory" % d])
    failed = len(problems)
    for p in problems:
        print("FAIL %s" % p)
    if not cells:
        print("FAIL %s: no fixture outputs with manifests (run verify/run-matrix)" % d)
        failed += 1
    rules = Counter()
    for c in cells:
        name = os.path.basename(c["path"])
        if c["outcome"] == "fail":
            failed += 1
            print("FAIL %s %s: %s" % (c["reader"], name, c["note"]))
        elif c["outcome"] == "xpass":
            failed += 1
            print("FAIL %s %s: predicted to fail by %s but reads correctly (stale rule)"
                  % (c["reader"], name, c["note"]))
        elif c["outcome"] == "xfail":
            rules[c["note"]] += 1
    passed = sum(1 for c in cells if c["outcome"] == "pass")
    for r in EXPECTED_FAILURES:
        print("expected failure %s (%s, %s): %d readings" % (r["id"], r["reader"], r["what"],
                                                              rules[r["id"]]))
    print("reader_matrix: %d readings of %d files by %d readers; %d expected failures"
          % (len(cells), len({c["path"] for c in cells}), len(READERS), sum(rules.values())))
    if "--write-doc" in flags:
        write_doc(markdown(cells, versions()))
        print("wrote %s" % DOC)
    print("reader_matrix: %d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv))
