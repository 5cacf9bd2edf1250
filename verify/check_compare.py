#!/usr/bin/env python3
"""check_compare.py DIR -- judge the closest-point comparisons tests/render.rs dumped to DIR
(target/compare-out, written when ORGMESH_COMPARE_DIR is set): each PAIR.json holds two
triangle meshes (vertices, triangles) and orgmesh's distances from every vertex of one to the
other's surface (a_to_b, b_to_a: distance and closest point per vertex, null for vertices no
face uses) and the Hausdorff distance.

trimesh's closest points on the same triangles must give the same distances to 1e-6
and the same closest points to 1e-6 wherever the nearest point is unique (a distance tie
between two triangles may pick either point; then only the distance is judged), and the
Hausdorff distance must be the larger of trimesh's two maxima to 1e-6.
trimesh.proximity.closest_point is used when its R-tree (the rtree package, pinned in
verify/requirements.txt) is installed; otherwise every point is tested against every triangle
with trimesh.triangles.closest_point, the exact kernel proximity.closest_point itself runs on
its candidates (same answer, no index).
Run with the verify venv python (numpy, trimesh).
"""

import glob
import json
import os
import sys

TOL = 1e-6


def closest_point(mesh, pts):
    """Closest points, distances and triangles of `pts` on `mesh` (see the module text)."""
    import numpy as np
    try:
        import rtree  # noqa: F401
        from trimesh.proximity import closest_point as cp
        return cp(mesh, pts)
    except ImportError:
        pass
    from trimesh.triangles import closest_point as kernel
    tris = mesh.triangles
    nt = len(tris)
    out_p = np.zeros((len(pts), 3))
    out_d = np.zeros(len(pts))
    out_t = np.zeros(len(pts), dtype=np.int64)
    step = max(1, 2000000 // max(nt, 1))
    for s in range(0, len(pts), step):
        chunk = pts[s:s + step]
        q = kernel(np.tile(tris, (len(chunk), 1, 1)), np.repeat(chunk, nt, axis=0)).reshape(len(chunk), nt, 3)
        d = np.linalg.norm(q - chunk[:, None, :], axis=2)
        k = d.argmin(axis=1)
        r = np.arange(len(chunk))
        out_p[s:s + step] = q[r, k]
        out_d[s:s + step] = d[r, k]
        out_t[s:s + step] = k
    return out_p, out_d, out_t


def judge(path):
    import numpy as np
    import trimesh
    with open(path) as f:
        d = json.load(f)
    meshes = {}
    for k in ("a", "b"):
        v = np.asarray(d[k]["vertices"], dtype=np.float64)
        t = np.asarray(d[k]["triangles"], dtype=np.int64)
        meshes[k] = trimesh.Trimesh(vertices=v, faces=t, process=False, validate=False)
    reasons = []
    maxima = []
    for src, dst, key in (("a", "b", "a_to_b"), ("b", "a", "b_to_a")):
        dist = d[key]["distances"]
        used = [k for k, x in enumerate(dist) if x is not None]
        pts = meshes[src].vertices[used]
        cp, td, _ = closest_point(meshes[dst], pts)
        ours = np.asarray([dist[k] for k in used])
        ours_cp = np.asarray([d[key]["closest"][k] for k in used])
        derr = np.abs(ours - td)
        if derr.max() > TOL:
            k = int(derr.argmax())
            reasons.append("%s: vertex %d distance %r, trimesh %r (|diff| %.3e)" % (key, used[k], ours[k], td[k], derr[k]))
        perr = np.linalg.norm(ours_cp - cp, axis=1)
        # Where the points differ but the distances agree, the nearest point is not unique.
        bad = np.nonzero((perr > TOL) & (derr > TOL))[0]
        if len(bad):
            k = int(bad[0])
            reasons.append("%s: vertex %d closest point %r, trimesh %r" % (key, used[k], ours_cp[k].tolist(), cp[k].tolist()))
        ties = int(np.count_nonzero(perr > TOL))
        maxima.append(float(td.max()))
        print("  %s %s: %d vertices, max |distance - trimesh| %.3e, max |point - trimesh| %.3e (%d ties)" % (os.path.basename(path), key, len(used), derr.max(), perr.max(), ties))
    if abs(d["hausdorff"] - max(maxima)) > TOL:
        reasons.append("Hausdorff %r, trimesh's %r" % (d["hausdorff"], max(maxima)))
    return reasons


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    files = sorted(glob.glob(os.path.join(sys.argv[1], "*.json")))
    if not files:
        print("check_compare: FAIL no PAIR.json in %s (tests/render.rs writes them with ORGMESH_COMPARE_DIR set)" % sys.argv[1])
        print("check_compare: 0 passed, 1 failed")
        return 1
    passed = failed = 0
    for p in files:
        try:
            reasons = judge(p)
        except Exception as e:  # a crash on one file is that file's failure
            reasons = ["%s: %s" % (type(e).__name__, e)]
        if reasons:
            failed += 1
            print("FAIL %s: %s" % (os.path.basename(p), "; ".join(reasons)))
        else:
            passed += 1
            print("PASS %s" % os.path.basename(p))
    print("check_compare: %d passed, %d failed" % (passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
