"""benches/peers/surface.py: the analytic object of benches/compare and the files made from it.

The truth is a surface of revolution with angular detail,
    r(θ, z) = 60 + 20 sin(π z / 200) + 5 cos(5θ) + 0.3 sin(37θ + z / 7),
sampled on a rows × cols grid: row i at z = i · 200 / rows (z ∈ [0, 200)), column j at
θ = 2π j / cols (a full turn). Everything benches/compare feeds the tools comes from here, so orgmesh,
PCL and Open3D get the same points: the range matrix (NPY + sidecar JSON), the organized cloud (binary
PCD, width = cols, height = rows), the unorganized cloud with the analytic normals (binary PLY).
Files are written row block by row block through numpy memmaps, so a 600 M-sample matrix never sits
in memory. Optional scanner noise: Gaussian on the radius, σ given, seeded per row (the same radii in
every file); distances are always measured to the noise-free r(θ, z).
"""
import json
import math
import os

import numpy as np

HEIGHT = 200.0
"""Height of the scanned band (rows cover [0, HEIGHT))."""


def radius(theta, z):
    """r(θ, z) of the truth."""
    return 60.0 + 20.0 * np.sin(np.pi * z / HEIGHT) + 5.0 * np.cos(5.0 * theta) + 0.3 * np.sin(37.0 * theta + z / 7.0)


def radius_gradient(theta, z):
    """(∂r/∂θ, ∂r/∂z) of the truth."""
    phase = 37.0 * theta + z / 7.0
    r_theta = -25.0 * np.sin(5.0 * theta) + 11.1 * np.cos(phase)
    r_z = 20.0 * np.pi / HEIGHT * np.cos(np.pi * z / HEIGHT) + 0.3 / 7.0 * np.cos(phase)
    return r_theta, r_z


def outward_normals(theta, z, rho):
    """Unit outward normals of the truth at (θ, z), as the gradient of F = ρ − r(θ, z) at radius ρ:
    ∇F = ρ̂ − (r_θ / ρ) θ̂ − r_z ẑ."""
    r_theta, r_z = radius_gradient(theta, z)
    c, s = np.cos(theta), np.sin(theta)
    t = r_theta / rho
    n = np.stack([c + t * s, s - t * c, -r_z], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def grid(rows, cols):
    """(z of each row, θ of each column, z step) of a rows × cols scan."""
    z_step = HEIGHT / rows
    return np.arange(rows) * z_step, np.arange(cols) * (2.0 * np.pi / cols), z_step


def radii_block(i0, i1, cols, rows, noise_sigma, seed):
    """Radii of rows i0..i1 (float64, (i1 − i0) × cols), noise seeded per row."""
    z_all, theta, _ = grid(rows, cols)
    z = z_all[i0:i1]
    r = radius(theta[None, :], z[:, None])
    if noise_sigma > 0:
        for k, i in enumerate(range(i0, i1)):
            r[k] += np.random.default_rng([seed, i]).normal(0.0, noise_sigma, cols)
    return r


def block_rows(cols, target_bytes=64 << 20, itemsize=8):
    """Rows per block so that one block of float64 work arrays stays near target_bytes."""
    return max(1, target_bytes // (cols * itemsize * 4))


def write_scan(path, rows, cols, dtype, noise_sigma=0.0, seed=0):
    """The range matrix as NPY (dtype float64 or float32) plus the sidecar NAME.json (z_step; the
    angle step is orgmesh's default, 360°/cols, a full turn). Returns the sidecar's content."""
    tmp = path + ".part"
    m = np.lib.format.open_memmap(tmp, mode="w+", dtype=dtype, shape=(rows, cols))
    step = block_rows(cols)
    for i0 in range(0, rows, step):
        i1 = min(rows, i0 + step)
        m[i0:i1] = radii_block(i0, i1, cols, rows, noise_sigma, seed)
    m.flush()
    del m
    os.replace(tmp, path)
    _, _, z_step = grid(rows, cols)
    sidecar = {"z_step": z_step}
    with open(os.path.splitext(path)[0] + ".json", "w") as f:
        json.dump(sidecar, f)
    return sidecar


def points_block(i0, i1, cols, rows, noise_sigma, seed, col_step=1):
    """xyz (float64) and outward normals of rows i0..i1, every col_step-th column, row-major."""
    z_all, theta, _ = grid(rows, cols)
    r = radii_block(i0, i1, cols, rows, noise_sigma, seed)[:, ::col_step]
    th = np.broadcast_to(theta[::col_step][None, :], r.shape)
    z = np.broadcast_to(z_all[i0:i1][:, None], r.shape)
    xyz = np.stack([r * np.cos(th), r * np.sin(th), z], axis=-1)
    return xyz.reshape(-1, 3), outward_normals(th, z, r).reshape(-1, 3)


def write_pcd(path, rows, cols, noise_sigma=0.0, seed=0):
    """The organized cloud: binary PCD, fields x y z float32, width = cols, height = rows (PCL's
    organized layout: point (row, col) at index row · width + col)."""
    header = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n"
        f"WIDTH {cols}\nHEIGHT {rows}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {rows * cols}\nDATA binary\n"
    ).encode("ascii")
    tmp = path + ".part"
    with open(tmp, "wb") as f:
        f.write(header)
        step = block_rows(cols)
        for i0 in range(0, rows, step):
            xyz, _ = points_block(i0, min(rows, i0 + step), cols, rows, noise_sigma, seed)
            f.write(xyz.astype("<f4").tobytes())
    os.replace(tmp, path)


def write_ply_cloud(path, rows, cols, noise_sigma=0.0, seed=0, stride=1):
    """The unorganized cloud for Open3D: binary PLY, x y z nx ny nz as doubles (the analytic outward
    normals), every stride-th row and column (stride 1: the same points as the scan). Returns the
    number of points."""
    row_ids = range(0, rows, stride)
    n_cols = len(range(0, cols, stride))
    n = len(row_ids) * n_cols
    header = (
        "ply\nformat binary_little_endian 1.0\ncomment benches/compare: the analytic object\n"
        f"element vertex {n}\nproperty double x\nproperty double y\nproperty double z\n"
        "property double nx\nproperty double ny\nproperty double nz\nend_header\n"
    ).encode("ascii")
    tmp = path + ".part"
    with open(tmp, "wb") as f:
        f.write(header)
        step = max(stride, block_rows(cols) // stride * stride)
        for i0 in range(0, rows, step):
            i1 = min(rows, i0 + step)
            xyz, nrm = points_block(i0, i1, cols, rows, noise_sigma, seed, col_step=stride)
            keep = np.arange(i0, i1)[::stride] - i0
            xyz = xyz.reshape(i1 - i0, n_cols, 3)[keep].reshape(-1, 3)
            nrm = nrm.reshape(i1 - i0, n_cols, 3)[keep].reshape(-1, 3)
            f.write(np.concatenate([xyz, nrm], axis=1).astype("<f8").tobytes())
    os.replace(tmp, path)
    return n


def max_spacing(rows, cols, stride=1):
    """Largest distance between grid neighbours on the surface: max(z step, r_max · θ step) × stride."""
    _, _, z_step = grid(rows, cols)
    r_max = 60.0 + 20.0 + 5.0 + 0.3
    return stride * max(z_step, r_max * 2.0 * math.pi / cols)
