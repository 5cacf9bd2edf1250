"""benches/peers/metrics.py: what benches/compare measures on every output mesh, the same way for
every tool: watertightness (trimesh) and distance to the analytic truth (surface.py) both ways.

mesh → truth: n points sampled uniformly by area on the mesh (seeded); each point's distance to the
truth is the first-order distance |F| / |∇F| with F = ρ − r(θ, z) at the point's cylindrical
(ρ, θ, z) (exact to O(d² · curvature), far below the figures reported here).
truth → mesh: n points sampled uniformly by area on the truth (seeded rejection sampling); each
point's exact Euclidean distance to the nearest triangle of the mesh. The nearest triangle is found
through k-d trees over triangle centroids, one per class of triangle size, each queried with the
radius (best distance so far + the class's largest centroid-to-vertex distance): no triangle outside
that ball can be nearer, so the result is exact, not a nearest-sample approximation.
Both directions keep only points with z inside the band [margin, HEIGHT − margin] (the truth has no
ends; the tools close or fray the tube's ends differently, and a cap is not a deviation from r(θ, z)).
"""
import numpy as np
import trimesh
from scipy.spatial import cKDTree

import surface


def load(path):
    """(trimesh with coincident vertices merged, faces triangulated) of a mesh file."""
    return trimesh.load(path, force="mesh", process=True)


def watertight(mesh):
    """trimesh's verdicts: every edge shared by exactly two faces; consistent winding."""
    return bool(mesh.is_watertight), bool(mesh.is_winding_consistent)


def _areas(tri):
    return 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


def sample_mesh(vertices, faces, n, rng):
    tri = vertices[faces]
    cdf = np.cumsum(_areas(tri))
    idx = np.minimum(np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right"), len(cdf) - 1)
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    t = tri[idx]
    return t[:, 0] + u[:, None] * (t[:, 1] - t[:, 0]) + v[:, None] * (t[:, 2] - t[:, 0])


def sample_truth(n, z_lo, z_hi, rng):
    """n points uniform by area on the truth between heights z_lo and z_hi (rejection sampling on
    the area element sqrt(r² (1 + r_z²) + r_θ²) dθ dz)."""
    bound = None
    out = []
    have = 0
    while have < n:
        m = 2 * (n - have) + 1024
        th = rng.random(m) * 2.0 * np.pi
        z = z_lo + rng.random(m) * (z_hi - z_lo)
        r = surface.radius(th, z)
        r_theta, r_z = surface.radius_gradient(th, z)
        w = np.sqrt(r * r * (1.0 + r_z * r_z) + r_theta * r_theta)
        if bound is None:
            bound = 1.25 * w.max()
        keep = rng.random(m) * bound < w
        th, z, r = th[keep], z[keep], r[keep]
        out.append(np.stack([r * np.cos(th), r * np.sin(th), z], axis=1))
        have += len(th)
    return np.concatenate(out)[:n]


def distance_to_truth(points):
    """First-order distance of each point to the truth surface (module doc)."""
    rho = np.hypot(points[:, 0], points[:, 1])
    th = np.mod(np.arctan2(points[:, 1], points[:, 0]), 2.0 * np.pi)
    z = points[:, 2]
    r_theta, r_z = surface.radius_gradient(th, z)
    g = np.sqrt(1.0 + (r_theta / np.maximum(rho, 1e-12)) ** 2 + r_z * r_z)
    return np.abs(rho - surface.radius(th, z)) / g


def distance_to_mesh(vertices, faces, queries, chunk=20000):
    """Exact distance of each query point to the nearest triangle (module doc)."""
    tri = vertices[faces]
    cent = tri.mean(axis=1)
    reach = np.linalg.norm(tri - cent[:, None, :], axis=2).max(axis=1)
    med = max(float(np.median(reach)), 1e-12)
    # size classes: reach ≤ 2·median, then factors of 4 (the big cap fans, long Poisson slivers)
    bounds = [2.0 * med]
    while bounds[-1] < reach.max():
        bounds.append(bounds[-1] * 4.0)
    cls = np.searchsorted(np.array(bounds), reach)
    classes = []
    for c in range(len(bounds)):
        ids = np.nonzero(cls == c)[0]
        if len(ids):
            classes.append((ids, cKDTree(cent[ids]), float(reach[ids].max())))
    del cent
    classes.sort(key=lambda x: -len(x[0]))
    best = np.empty(len(queries))
    for q0 in range(0, len(queries), chunk):
        q = queries[q0:q0 + chunk]
        # an upper bound: the exact distance to the triangles of the 8 nearest centroids of the largest class
        ids0, tree0, _ = classes[0]
        k = min(8, len(ids0))
        _, nn = tree0.query(q, k=k)
        nn = nn.reshape(len(q), k)
        cand = ids0[nn].ravel()
        qq = np.repeat(q, k, axis=0)
        d = np.linalg.norm(trimesh.triangles.closest_point(tri[cand], qq) - qq, axis=1).reshape(len(q), k)
        b = d.min(axis=1)
        for ids, tree, rmax in classes:
            hits = tree.query_ball_point(q, r=b + rmax)
            lens = np.fromiter((len(h) for h in hits), dtype=np.int64, count=len(hits))
            if lens.sum() == 0:
                continue
            owner = np.repeat(np.arange(len(q)), lens)
            cand = ids[np.concatenate([np.asarray(h, dtype=np.int64) for h in hits if len(h)])]
            for s0 in range(0, len(cand), 4_000_000):
                sl = slice(s0, s0 + 4_000_000)
                qq = q[owner[sl]]
                d = np.linalg.norm(trimesh.triangles.closest_point(tri[cand[sl]], qq) - qq, axis=1)
                np.minimum.at(b, owner[sl], d)
        best[q0:q0 + chunk] = b
    return best


def stats(d):
    return {"n": int(len(d)), "mean": float(d.mean()), "p99": float(np.percentile(d, 99)), "max": float(d.max())} if len(d) else {"n": 0}


def distances(mesh, n_mesh, n_truth, margin, seed):
    """Both directions' figures (module doc) of a loaded mesh."""
    v = np.asarray(mesh.vertices, dtype=np.float64)
    f = np.asarray(mesh.faces, dtype=np.int64)
    z_lo, z_hi = margin, surface.HEIGHT - margin
    rng = np.random.default_rng(seed)
    p = sample_mesh(v, f, n_mesh, rng)
    p = p[(p[:, 2] >= z_lo) & (p[:, 2] <= z_hi)]
    q = sample_truth(n_truth, z_lo, z_hi, rng)
    return {"mesh_to_truth": stats(distance_to_truth(p)), "truth_to_mesh": stats(distance_to_mesh(v, f, q))}
