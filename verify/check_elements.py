#!/usr/bin/env python3
"""check_elements.py DIR: the volume-element meshes (.vtu) checked with VTK itself and meshio.

For every NAME.elements-MODE.vtu in DIR (written with the sibling mesh
NAME.elements-MODE-quad.ply and its report):
  * VTK reads it; every cell is a hexahedron, in object mode a wedge stored as a hexahedron
    with its axis edge collapsed (nodes o0 a b o0 o1 d c o1: VTK 9.6 and 9.7 disagree on
    VTK_WEDGE's orientation, see docs/EXCHANGE.md), and the cell count is (rows-1) x (cols on a
    full turn, cols-1 on a sector) from the report;
  * vtkMeshQuality's signed volume of every cell is > 0 (VTK's own node-order convention: an
    inverted element is negative);
  * their sum equals the report volume once the convention for non-planar sheet quads is
    accounted for: VTK integrates the bilinear (isoparametric) face, whose cone volume is the
    mean of the two diagonal splits, while the boundary mesh (and its report) splits each quad
    along its first diagonal. The correction, sum over sheet quads of (other split - first
    split) / 2, is computed here from the nodes; then the two agree to 1e-9 (measured ~1e-15);
  * the elements conform: the exterior surface VTK extracts has no boundary and no
    non-manifold edges, it has exactly the faces the boundary of the (rows x cols, mode,
    closure) solid has -- an inner face that two neighbours do not share (a crack, a hanging
    node) shows up there as extra faces --, and no two nodes share a position;
  * meshio reads it with the same cells (the route into gmsh/FEM pre-processors).
Prints one line per file and `check_elements: N passed, M failed`.
"""
import glob
import json
import os
import sys

import meshio
# Only the non-rendering VTK modules: no display or OpenGL library is needed.
from vtkmodules.util.numpy_support import vtk_to_numpy
from vtkmodules.vtkCommonDataModel import VTK_HEXAHEDRON
from vtkmodules.vtkFiltersCore import vtkFeatureEdges
from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter
from vtkmodules.vtkFiltersVerdict import vtkMeshQuality
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

import numpy as np

VOL_TOL = 1e-9
# Sheet quads of each element as (p0, p1, p2, p3) in the boundary mesh's order (p0-p2 is the
# diagonal the boundary mesh uses): wedge (o0, a, b, o1, d, c) has the outer face a b c d;
# hexahedron (a_in, a_out, b_out, b_in, d_in, d_out, c_out, c_in) has the outer face
# a b c d and the inner face reversed from a: a d c b.
SHEET_QUADS = {6: [(1, 2, 5, 4)], 8: [(1, 2, 6, 5), (0, 4, 7, 3)]}


def tet(a, b, c, d):
    return np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a)) / 6.0


def bilinear_correction(points, cells, first_bd):
    """first_bd[k]: element k's sheet quads start at corner b (interlaced even rows, where the
    b-d diagonal is the short one), so their first split is b-d rather than a-c."""
    ref = points[cells].mean(axis=1)
    corr = 0.0
    for q in SHEET_QUADS[cells.shape[1]]:
        # The same quad listed from b: rotate the outer (a, b, c, d) once, the inner reversed
        # (a, d, c, b) three times.
        rot = (q[1], q[2], q[3], q[0]) if q[0] != 0 else (q[3], q[0], q[1], q[2])
        idx = np.where(first_bd[:, None], np.asarray(rot)[None, :], np.asarray(q)[None, :])
        p0, p1, p2, p3 = (points[cells[np.arange(len(cells)), idx[:, k]]] for k in range(4))
        first = tet(ref, p0, p1, p2) + tet(ref, p0, p2, p3)
        other = tet(ref, p0, p1, p3) + tet(ref, p1, p2, p3)
        corr += float(np.sum(other - first)) / 2.0
    return corr


def check(path):
    reasons = []
    base = os.path.basename(path)[: -len(".vtu")]
    stem, mode = base.rsplit("-", 1)
    report_path = os.path.join(os.path.dirname(path), "%s-%s-quad.ply.report.json" % (stem, mode))
    if not os.path.exists(report_path):
        return ["no report %s" % report_path]
    rep = json.load(open(report_path))
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(path)
    reader.Update()
    grid = reader.GetOutput()
    n = grid.GetNumberOfCells()
    cell_cols = rep["cols"] if rep["closure"] == "full" else rep["cols"] - 1
    want = (rep["rows"] - 1) * cell_cols
    if n != want:
        reasons.append("%d cells, expected %d" % (n, want))
    types = {grid.GetCellType(k) for k in range(n)}
    if types != {VTK_HEXAHEDRON}:
        reasons.append("cell types %s, expected {%d}" % (sorted(types), VTK_HEXAHEDRON))
    q = vtkMeshQuality()
    q.SetInputData(grid)
    q.SetHexQualityMeasureToVolume()
    q.SetWedgeQualityMeasureToVolume()
    q.Update()
    vols = vtk_to_numpy(q.GetOutput().GetCellData().GetArray("Quality"))
    bad = int((vols <= 0).sum())
    if bad:
        reasons.append("%d cells with non-positive VTK volume (min %g)" % (bad, vols.min()))
    total = float(vols.sum())
    m = meshio.read(path)
    cells = np.vstack([c.data for c in m.cells])
    if mode == "object":
        collapsed = (cells[:, 0] == cells[:, 3]) & (cells[:, 4] == cells[:, 7])
        if not collapsed.all():
            reasons.append("%d object-mode cells are not collapsed-edge wedges" % int((~collapsed).sum()))
    rows_of = np.arange(len(cells)) // cell_cols
    first_bd = (rows_of % 2 == 0) if rep.get("sampling") == "interlaced" else np.zeros(len(cells), dtype=bool)
    expect = rep["volume"] + bilinear_correction(np.asarray(m.points, dtype=np.float64), cells, first_bd)
    if abs(total - expect) > VOL_TOL * abs(expect):
        reasons.append("VTK volume sum %.12g != report %.12g + bilinear correction = %.12g"
                       % (total, rep["volume"], expect))
    surf = vtkDataSetSurfaceFilter()
    surf.SetInputData(grid)
    fe = vtkFeatureEdges()
    fe.SetInputConnection(surf.GetOutputPort())
    fe.BoundaryEdgesOn()
    fe.NonManifoldEdgesOn()
    fe.FeatureEdgesOff()
    fe.ManifoldEdgesOff()
    fe.Update()
    # Zero-length edges do not count: a collapsed hexahedron's cap face (o0 a b o0) has one
    # (o0-o0), which bounds no area and which the feature filter reports as a boundary edge.
    fo = fe.GetOutput()
    open_edges = 0
    for k in range(fo.GetNumberOfCells()):
        c = fo.GetCell(k)
        p0, p1 = fo.GetPoint(c.GetPointId(0)), fo.GetPoint(c.GetPointId(1))
        if p0 != p1:
            open_edges += 1
    if open_edges:
        reasons.append("exterior surface has %d boundary/non-manifold edges" % open_edges)
    surf.Update()
    exterior = surf.GetOutput().GetNumberOfCells()
    # Outer sheet faces (object: one per cell; scene: sheet and cut-off side), the top and bottom
    # rows' faces, and on a sector the two side walls' faces.
    sheets = 1 if mode == "object" else 2
    want_ext = sheets * want + 2 * cell_cols + (0 if rep["closure"] == "full" else 2 * (rep["rows"] - 1))
    if exterior != want_ext:
        reasons.append("exterior surface has %d faces, the solid's boundary has %d (elements that "
                       "do not share whole faces)" % (exterior, want_ext))
    pts = np.asarray(m.points, dtype=np.float64)
    dup = len(pts) - len(np.unique(pts, axis=0))
    if dup:
        reasons.append("%d nodes share their position with another node (unjoined elements)" % dup)
    mcells = sum(len(c.data) for c in m.cells)
    if mcells != n or len(m.points) != grid.GetNumberOfPoints():
        reasons.append("meshio reads %d cells / %d points, VTK %d / %d" % (mcells, len(m.points), n, grid.GetNumberOfPoints()))
    return reasons


def main():
    if len(sys.argv) != 2:
        print("usage: check_elements.py DIR")
        return 2
    files = sorted(glob.glob(os.path.join(sys.argv[1], "*.vtu")))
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
        print("FAIL: no .vtu files in %s" % sys.argv[1])
    print("check_elements: %d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
