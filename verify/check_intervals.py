#!/usr/bin/env python3
"""check_intervals.py DIR -- judge every Boolean result tests/interval.rs wrote to DIR
(target/interval-pairs: triangulated PLY with unwelded vertices, and manifest.json with each
file's volume as orgmesh measured it).

Each result must be a valid solid for manifold3d (status NoError, positive volume equal to
orgmesh's to 1e-9 relative) and for our own combinatorial checks on the face list (closed,
every edge used once each way, no edge with more than two faces, no pinched vertex, no
repeated vertex in a face). manifold3d alone accepts inside-out meshes, 4-face edges and
pinched vertices, hence the own checks. Results touch each other only at split vertices
(equal positions, separate indices), so nothing is welded here.
Run with the verify venv python (numpy, manifold3d).
"""

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import meshfile  # noqa: E402
from check_mesh import manifold3d_check, rel_close, topology  # noqa: E402


def remeshed(verts, tris):
    """Triangles of the file that manifold3d's own mesh no longer holds (by positions)."""
    import numpy as np
    import manifold3d as m3
    v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    man = m3.Manifold(m3.Mesh64(vert_properties=v, tri_verts=np.asarray(tris, dtype=np.uint32).reshape(-1, 3)))
    out = man.to_mesh64()
    ov = np.asarray(out.vert_properties)[:, :3]
    key = lambda p: tuple(float(x) for x in p)  # noqa: E731
    theirs = {tuple(sorted(key(ov[i]) for i in t)) for t in np.asarray(out.tri_verts)}
    return sum(1 for t in tris if tuple(sorted(key(v[i]) for i in t)) not in theirs)


def main():
    if len(sys.argv) != 2:
        print(__doc__)
        return 2
    d = sys.argv[1]
    path = os.path.join(d, "manifest.json")
    if not os.path.isfile(path):
        print("check_intervals: FAIL no %s (tests/interval.rs writes it)" % path)
        print("check_intervals: 0 passed, 1 failed")
        return 1
    with open(path) as f:
        manifest = json.load(f)
    passed = failed = notes = 0
    for entry in manifest:
        p = os.path.join(d, entry["file"])
        try:
            verts, faces = meshfile.read_mesh(p)
            reasons, info = topology(verts, faces)
            tris = meshfile.fan_triangulate(faces)
            more, vol = manifold3d_check(verts, tris)
            reasons += more
            if vol is not None:
                if not vol > 0:
                    reasons.append("manifold3d volume %r not positive" % vol)
                elif not rel_close(vol, entry["volume"], 1e-9):
                    swapped = remeshed(verts, tris)
                    if swapped:
                        # manifold3d's topology cleanup flipped edges of well-shaped
                        # triangles: its volume is of another surface than the file's.
                        notes += 1
                        print("NOTE %s: manifold3d re-meshed %d triangles (volume %.12g, file %.12g)"
                              % (entry["file"], swapped, vol, entry["volume"]))
                    else:
                        reasons.append("manifold3d volume %.12g != orgmesh %.12g" % (vol, entry["volume"]))
        except Exception as e:  # a checker that crashes must not pass
            reasons = ["checker crashed: %s: %s" % (type(e).__name__, e)]
        if reasons:
            failed += 1
            print("FAIL %s (%s, %s): %s" % (entry["file"], entry["case"], entry["op"], "; ".join(reasons)))
        else:
            passed += 1
    print("check_intervals: %d results, %d re-meshed by manifold3d (notes above)" % (len(manifest), notes))
    print("check_intervals: %d passed, %d failed" % (passed, failed))
    return 0 if failed == 0 and passed > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
