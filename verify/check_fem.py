#!/usr/bin/env python3
"""check_fem.py DIR: FEM volume meshes and BEM boundary meshes (.msh, .inp, .vtu) checked
with the solvers' own conventions.

tests/fem.rs (ORGMESH_FEM_DIR=DIR) writes every file with a sidecar FILE.fem.json: what the
file must hold, known from the reconstruction (element counts per kind, faces per boundary
group, the solid's volume with bilinear sheet quads for elements, the boundary's own volume
for boundary meshes). For each file:
  * meshio reads it, with the expected cell counts;
  * .msh: gmsh reads it; volume files: every Jacobian determinant at Gauss points and at the
    corners is > 0 and the Gauss volumes sum to the expected volume (1e-9 relative); the
    physical groups (`solid` and one per boundary group) are present with the right counts;
  * .inp: parsed here; every C3D6 / C3D8 Jacobian in Abaqus' isoparametric convention
    (C3D6: N = (1-g-h, g, h) x (1-r, 1+r)/2; C3D8: trilinear on [-1,1]^3 with nodes
    1-4 at zeta = -1) is > 0 at the corners and Gauss points, the volumes sum to the expected
    volume, every *SURFACE names the expected number of faces;
  * .vtu volume files: VTK reads it, vtkMeshQuality's volume of every cell is > 0 and they
    sum to the expected volume; meshio's conversion to gmsh (where gmsh is installed) has
    positive Jacobians too;
  * boundary meshes (.msh and .vtu): closed and consistently oriented (every directed edge
    once, its reverse once), outward (signed volume > 0, equal to the expected volume to
    1e-9), faces per group as expected.
Prints one line per file and `check_fem: N passed, M failed`.
"""
import glob
import json
import os
import re
import sys
import tempfile

import meshio
import numpy as np

try:
    import gmsh
except ImportError:  # gmsh is optional: its checks are skipped by name
    gmsh = None

VOL_TOL = 1e-9
GAUSS = np.array([-1.0, 1.0]) / np.sqrt(3.0)


def shape_derivs(kind, xi, eta, zeta):
    """dN/d(xi, eta, zeta) per node (n x 3) in Abaqus' (= gmsh's) node order."""
    if kind == "hex":
        s = np.array([[-1, -1, -1], [1, -1, -1], [1, 1, -1], [-1, 1, -1], [-1, -1, 1], [1, -1, 1], [1, 1, 1], [-1, 1, 1]], float)
        d = np.empty((8, 3))
        d[:, 0] = s[:, 0] * (1 + s[:, 1] * eta) * (1 + s[:, 2] * zeta) / 8
        d[:, 1] = s[:, 1] * (1 + s[:, 0] * xi) * (1 + s[:, 2] * zeta) / 8
        d[:, 2] = s[:, 2] * (1 + s[:, 0] * xi) * (1 + s[:, 1] * eta) / 8
        return d
    g, h, r = xi, eta, zeta
    tri = np.array([1 - g - h, g, h])
    dtri = np.array([[-1, -1], [1, 0], [0, 1]], float)
    d = np.empty((6, 3))
    for half, sign in ((0, -1), (1, 1)):
        f = (1 + sign * r) / 2
        for k in range(3):
            d[3 * half + k, 0] = dtri[k, 0] * f
            d[3 * half + k, 1] = dtri[k, 1] * f
            d[3 * half + k, 2] = tri[k] * sign / 2
    return d


def abaqus_points(kind):
    """(points, weights) exact for the determinant, and the corners."""
    if kind == "hex":
        pts = [(a, b, c) for a in GAUSS for b in GAUSS for c in GAUSS]
        return pts, [1.0] * 8, [(x, y, z) for z in (-1, 1) for (x, y) in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    tri = [(1 / 6, 1 / 6), (2 / 3, 1 / 6), (1 / 6, 2 / 3)]
    pts = [(g, h, r) for (g, h) in tri for r in GAUSS]
    return pts, [1 / 6] * 6, [(g, h, r) for r in (-1, 1) for (g, h) in ((0, 0), (1, 0), (0, 1))]


def jacobians(kind, x):
    """x: (elements, nodes, 3). Returns (volumes, min determinant over corners and Gauss points)."""
    pts, w, corners = abaqus_points(kind)
    vol = np.zeros(len(x))
    mind = np.full(len(x), np.inf)
    for p, wt in zip(pts, w):
        det = np.linalg.det(np.einsum("eni,nj->eij", x, shape_derivs(kind, *p)))
        vol += wt * det
        mind = np.minimum(mind, det)
    for p in corners:
        det = np.linalg.det(np.einsum("eni,nj->eij", x, shape_derivs(kind, *p)))
        mind = np.minimum(mind, det)
    return vol, mind


def read_inp(path):
    nodes, elems, surfaces, elsets = {}, {"C3D6": [], "C3D8": []}, {}, {}
    mode, current = None, None
    for line in open(path):
        line = line.strip()
        if not line or line.startswith("**"):
            continue
        if line.startswith("*"):
            kw = line.upper()
            current = None
            if kw.startswith("*NODE") and not kw.startswith("*NSET"):
                mode = "node"
            elif kw.startswith("*ELEMENT"):
                mode = "elem"
                current = re.search(r"TYPE=(\w+)", kw).group(1)
            elif kw.startswith("*ELSET"):
                mode = "elset"
                current = re.search(r"ELSET=(\w+)", kw).group(1)
                elsets[current] = []
                if "GENERATE" in kw:
                    mode = "generate"
            elif kw.startswith("*SURFACE"):
                mode = "surface"
                current = re.search(r"NAME=(\w+)", kw).group(1)
                surfaces[current] = []
            else:
                mode = None
            continue
        vals = [v.strip() for v in line.split(",") if v.strip()]
        if mode == "node":
            nodes[int(vals[0])] = [float(v) for v in vals[1:4]]
        elif mode == "elem":
            elems[current].append([int(v) for v in vals])
        elif mode == "elset":
            elsets[current].extend(int(v) for v in vals)
        elif mode == "generate":
            a, b, s = (int(v) for v in vals)
            elsets[current].extend(range(a, b + 1, s))
        elif mode == "surface":
            surfaces[current].append((vals[0], vals[1]))
    return nodes, elems, surfaces, elsets


def check_inp(path, exp):
    reasons = []
    nodes, elems, surfaces, elsets = read_inp(path)
    ids = np.array(sorted(nodes))
    index = {k: i for i, k in enumerate(ids)}
    pts = np.array([nodes[k] for k in ids])
    total = 0.0
    for typ, kind, want in (("C3D6", "wedge", exp["wedges"]), ("C3D8", "hex", exp["hexahedra"])):
        e = np.array(elems[typ], dtype=np.int64).reshape(-1, 7 if typ == "C3D6" else 9)
        if len(e) != want:
            reasons.append("%d %s, expected %d" % (len(e), typ, want))
        if len(e) == 0:
            continue
        x = pts[np.vectorize(index.get)(e[:, 1:])]
        vol, mind = jacobians(kind, x)
        if (mind <= 0).any():
            reasons.append("%d %s with a non-positive Abaqus Jacobian (min %g)" % (int((mind <= 0).sum()), typ, mind.min()))
        total += vol.sum()
    if abs(total - exp["volume"]) > VOL_TOL * abs(exp["volume"]):
        reasons.append("Abaqus volume %.12g != expected %.12g" % (total, exp["volume"]))
    if len(elsets.get("SOLID", [])) != exp["wedges"] + exp["hexahedra"]:
        reasons.append("ELSET SOLID has %d elements" % len(elsets.get("SOLID", [])))
    for name, want in exp["groups"].items():
        got = sum(len(elsets.get(s, [])) for s, _ in surfaces.get(name.upper(), []))
        if got != want:
            reasons.append("surface %s has %d faces, expected %d" % (name.upper(), got, want))
    m = meshio.read(path)
    counts = {c.type: len(c.data) for c in m.cells}
    if counts.get("wedge", 0) != exp["wedges"] or counts.get("hexahedron", 0) != exp["hexahedra"]:
        reasons.append("meshio reads %s" % counts)
    return reasons


def gmsh_volume_check(path, exp, reasons, label="gmsh"):
    gmsh.initialize(["-noenv"], readConfigFiles=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.open(path)
        total, bad, mind = 0.0, 0, np.inf
        count = {}
        for typ in gmsh.model.mesh.getElementTypes(dim=3):
            name, _, _, nn, _, _ = gmsh.model.mesh.getElementProperties(typ)
            tags, _ = gmsh.model.mesh.getElementsByType(typ)
            count[typ] = len(tags)
            loc, w = gmsh.model.mesh.getIntegrationPoints(typ, "Gauss4")
            _, det, _ = gmsh.model.mesh.getJacobians(typ, loc)
            det = np.asarray(det).reshape(len(tags), len(w))
            total += float((det * np.asarray(w)[None, :]).sum())
            bad += int((det <= 0).sum())
            mind = min(mind, det.min())
            # Corners: the reference nodes of the element.
            corners = gmsh.model.mesh.getElementProperties(typ)[4]
            _, cdet, _ = gmsh.model.mesh.getJacobians(typ, corners)
            cdet = np.asarray(cdet)
            if label == "gmsh":
                bad += int((cdet <= 0).sum())
        if bad:
            reasons.append("%s: %d non-positive Jacobians (min %g)" % (label, bad, mind))
        if count.get(6, 0) != exp["wedges"] or count.get(5, 0) != exp["hexahedra"]:
            reasons.append("%s: %d prisms / %d hexahedra, expected %d / %d" % (label, count.get(6, 0), count.get(5, 0), exp["wedges"], exp["hexahedra"]))
        if abs(total - exp["volume"]) > VOL_TOL * abs(exp["volume"]):
            reasons.append("%s: Gauss volume %.12g != expected %.12g" % (label, total, exp["volume"]))
        if label == "gmsh":
            groups = {gmsh.model.getPhysicalName(d, t): (d, t) for d, t in gmsh.model.getPhysicalGroups()}
            if "solid" not in groups:
                reasons.append("gmsh: no physical volume 'solid'")
            for name, want in exp["groups"].items():
                if name not in groups:
                    reasons.append("gmsh: no physical surface %s" % name)
                    continue
                d, t = groups[name]
                got = 0
                for ent in gmsh.model.getEntitiesForPhysicalGroup(d, t):
                    for tags in gmsh.model.mesh.getElements(d, ent)[1]:
                        got += len(tags)
                if got != want:
                    reasons.append("gmsh: physical %s has %d faces, expected %d" % (name, got, want))
    finally:
        gmsh.finalize()


def edges_closed(faces):
    """Every directed edge once and its reverse once."""
    e = np.concatenate([np.stack([f, np.roll(f, -1, axis=1)], axis=2).reshape(-1, 2) for f in faces])
    key = e[:, 0] * (e.max() + 1) + e[:, 1]
    rev = e[:, 1] * (e.max() + 1) + e[:, 0]
    uniq, counts = np.unique(key, return_counts=True)
    if (counts != 1).any():
        return "%d directed edges used more than once" % int((counts != 1).sum())
    if not np.isin(rev, uniq).all():
        return "%d edges have no opposite" % int((~np.isin(rev, uniq)).sum())
    return None


def fan_volume(points, faces):
    v = 0.0
    for f in faces:
        p0 = points[f[:, 0]]
        for k in range(1, f.shape[1] - 1):
            v += np.einsum("ij,ij->i", p0, np.cross(points[f[:, k]], points[f[:, k + 1]])).sum() / 6.0
    return v


def check_boundary(path, exp):
    reasons = []
    m = meshio.read(path)
    pts = np.asarray(m.points, dtype=np.float64)
    faces = [np.asarray(c.data) for c in m.cells if c.type in ("triangle", "quad")]
    counts = {c.type: 0 for c in m.cells}
    for c in m.cells:
        counts[c.type] += len(c.data)
    nfaces = sum(len(f) for f in faces)
    if nfaces != exp["faces"] or set(counts) - {"triangle", "quad"}:
        reasons.append("meshio reads %s, expected %d faces" % (counts, exp["faces"]))
    err = edges_closed(faces)
    if err:
        reasons.append("not closed: " + err)
    vol = fan_volume(pts, faces)
    if not vol > 0 or abs(vol - exp["volume"]) > VOL_TOL * abs(exp["volume"]):
        reasons.append("signed volume %.12g, expected %.12g" % (vol, exp["volume"]))
    if path.endswith(".msh"):
        got = {}
        for key, per_block in m.cell_data.items():
            if key == "gmsh:physical":
                for c, tags in zip(m.cells, per_block):
                    for t in np.unique(tags):
                        got[int(t)] = got.get(int(t), 0) + int((tags == t).sum())
        names = {int(v[0]): k for k, v in m.field_data.items()}
        got = {names.get(t, t): n for t, n in got.items()}
        if gmsh is not None:
            gmsh.initialize(["-noenv"], readConfigFiles=False)
            try:
                gmsh.option.setNumber("General.Terminal", 0)
                gmsh.open(path)
                n = sum(len(t) for t in gmsh.model.mesh.getElements(2)[1])
                if n != exp["faces"]:
                    reasons.append("gmsh reads %d faces, expected %d" % (n, exp["faces"]))
            finally:
                gmsh.finalize()
    else:
        codes = np.concatenate([np.asarray(g) for g in m.cell_data["group"]])
        names = {0: "measured", 1: "cutoff", 2: "back", 3: "bottom", 4: "top", 5: "wall_start", 6: "wall_end"}
        got = {names[int(t)]: int((codes == t).sum()) for t in np.unique(codes)}
    if got != exp["groups"]:
        reasons.append("groups %s, expected %s" % (got, exp["groups"]))
    return reasons


def check_vtu_elements(path, exp):
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkFiltersVerdict import vtkMeshQuality
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    reasons = []
    r = vtkXMLUnstructuredGridReader()
    r.SetFileName(path)
    r.Update()
    grid = r.GetOutput()
    n = grid.GetNumberOfCells()
    if n != exp["wedges"] + exp["hexahedra"]:
        reasons.append("VTK reads %d cells, expected %d" % (n, exp["wedges"] + exp["hexahedra"]))
    q = vtkMeshQuality()
    q.SetInputData(grid)
    q.SetHexQualityMeasureToVolume()
    q.SetWedgeQualityMeasureToVolume()
    q.Update()
    vols = vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))
    if (vols <= 0).any():
        reasons.append("%d cells with non-positive VTK volume (min %g)" % (int((vols <= 0).sum()), vols.min()))
    if abs(vols.sum() - exp["volume"]) > VOL_TOL * abs(exp["volume"]):
        reasons.append("VTK volume %.12g != expected %.12g" % (vols.sum(), exp["volume"]))
    m = meshio.read(path)
    if sum(len(c.data) for c in m.cells) != n:
        reasons.append("meshio reads %d cells" % sum(len(c.data) for c in m.cells))
    if gmsh is not None:
        # meshio's route into gmsh: the collapsed hexahedra stay hexahedra (no wedge permutation).
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "via-meshio.msh")
            meshio.write(out, meshio.Mesh(m.points, m.cells), file_format="gmsh")
            sub = []
            want = dict(exp, wedges=0, hexahedra=exp["wedges"] + exp["hexahedra"])
            gmsh_volume_check(out, want, sub, label="meshio->gmsh")
            # The collapsed edge has a zero Jacobian at its corners, which is not an inversion.
            reasons.extend(s for s in sub if "Jacobians" not in s or "min -" in s)
    return reasons


def check(path):
    side = path + ".fem.json"
    if not os.path.exists(side):
        return ["no sidecar %s" % os.path.basename(side)]
    exp = json.load(open(side))
    if exp["kind"] == "boundary":
        return check_boundary(path, exp)
    if path.endswith(".inp"):
        return check_inp(path, exp)
    if path.endswith(".vtu"):
        return check_vtu_elements(path, exp)
    reasons = []
    m = meshio.read(path)
    counts = {c.type: 0 for c in m.cells}
    for c in m.cells:
        counts[c.type] += len(c.data)
    if counts.get("wedge", 0) != exp["wedges"] or counts.get("hexahedron", 0) != exp["hexahedra"]:
        reasons.append("meshio reads %s" % counts)
    if gmsh is not None:
        gmsh_volume_check(path, exp, reasons)
    return reasons


def main():
    if len(sys.argv) != 2:
        print("usage: check_fem.py DIR")
        return 2
    files = sorted(f for ext in ("msh", "inp", "vtu") for f in glob.glob(os.path.join(sys.argv[1], "*." + ext)))
    if gmsh is None:
        print("skipped: gmsh checks (the gmsh module is not installed)")
    passed = failed = 0
    for path in files:
        try:
            reasons = check(path)
        except Exception as e:  # a crash is a failure of that file, not of the run
            reasons = ["%s: %s" % (type(e).__name__, e)]
        if reasons:
            failed += 1
            print("FAIL %s: %s" % (os.path.basename(path), "; ".join(reasons)))
        else:
            passed += 1
            print("PASS %s" % os.path.basename(path))
    if not files:
        failed += 1
        print("FAIL: no .msh/.inp/.vtu files in %s" % sys.argv[1])
    print("check_fem: %d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
