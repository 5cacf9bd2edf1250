"""benches/peers/open3d_run.py: one Open3D reconstruction as benches/compare times it (the whole
process from outside; the phases printed here, one JSON object on standard output, say where the
time goes).

  open3d_run.py poisson DEPTH IN.ply OUT.ply   create_from_point_cloud_poisson (width 0, scale 1.1,
                                              linear_fit off: Open3D's defaults), no density trim
  open3d_run.py bpa SPACING IN.ply OUT.ply     create_from_point_cloud_ball_pivoting with radii
                                              SPACING × (1, 2, 4) (SPACING: the cloud's largest grid
                                              neighbour distance, so the smallest ball spans a cell)
  open3d_run.py normals K IN.ply               estimate_normals on K nearest neighbours (timed only;
                                              the reconstructions use the analytic normals in IN.ply)
"""
import json
import sys
import time

t_start = time.perf_counter()
import open3d as o3d  # noqa: E402

t_import = time.perf_counter() - t_start


def main():
    mode, param, src = sys.argv[1], sys.argv[2], sys.argv[3]
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    t0 = time.perf_counter()
    pcd = o3d.io.read_point_cloud(src)
    out = {"import_s": t_import, "load_s": time.perf_counter() - t0, "points": len(pcd.points), "has_normals": pcd.has_normals()}
    if len(pcd.points) == 0:
        print(json.dumps(out))
        return 2
    t0 = time.perf_counter()
    if mode == "poisson":
        mesh, _densities = o3d.geometry.TriangleMesh.create_from_point_cloud_poisson(pcd, depth=int(param))
    elif mode == "bpa":
        s = float(param)
        mesh = o3d.geometry.TriangleMesh.create_from_point_cloud_ball_pivoting(pcd, o3d.utility.DoubleVector([s, 2 * s, 4 * s]))
    elif mode == "normals":
        pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=int(param)))
        out["run_s"] = time.perf_counter() - t0
        print(json.dumps(out))
        return 0
    else:
        print(f"unknown mode {mode}", file=sys.stderr)
        return 1
    out["run_s"] = time.perf_counter() - t0
    out["vertices"], out["triangles"] = len(mesh.vertices), len(mesh.triangles)
    t0 = time.perf_counter()
    ok = o3d.io.write_triangle_mesh(sys.argv[4], mesh, write_ascii=False, compressed=False, write_vertex_normals=False, write_vertex_colors=False)
    out["save_s"] = time.perf_counter() - t0
    print(json.dumps(out))
    return 0 if ok else 3


if __name__ == "__main__":
    sys.exit(main())
