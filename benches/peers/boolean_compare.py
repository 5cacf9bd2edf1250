"""benches/peers/boolean_compare.py: the general Boolean library measured (docs/BOOLEANS.md).

orgmesh's `boolean` (boolmesh, pure Rust) against Manifold (the C++ library, through its Python
wheel manifold3d) on the same inputs:
  * two scan solids about perpendicular axes, ~N triangles each (orgmesh reconstructions of an
    analytic object; the second turned so that its axis is x, and moved off centre): union,
    intersection, difference — wall time and peak RSS of the whole process, volumes, validity,
    and the identity vol(A ∪ B) + vol(A ∩ B) = vol(A) + vol(B);
  * degenerate operands (identical, touching, coplanar, disjoint, nested, an empty result) on
    cuboids whose results are known exactly.
Usage: boolean_compare.py --bin ORGMESH --out REPORT.md [--triangles N] [--work DIR]
"""
import argparse
import json
import math
import os
import subprocess
import sys
import time

import numpy as np

MIB = 1 << 20


def write_ply(path, verts, tris):
    """Binary little-endian PLY: double vertices, int32 triangles (what orgmesh writes)."""
    verts = np.ascontiguousarray(verts, dtype="<f8")
    tris = np.ascontiguousarray(tris, dtype="<i4")
    rec = np.zeros(len(tris), dtype=[("n", "u1"), ("v", "<i4", (3,))])
    rec["n"] = 3
    rec["v"] = tris
    with open(path, "wb") as f:
        f.write(("ply\nformat binary_little_endian 1.0\nelement vertex %d\nproperty double x\nproperty double y\n"
                 "property double z\nelement face %d\nproperty list uchar int vertex_indices\nend_header\n"
                 % (len(verts), len(tris))).encode())
        f.write(verts.tobytes())
        f.write(rec.tobytes())


def read_ply(path):
    """The PLYs this script and orgmesh write (binary, double vertices, triangles)."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    head = data[:end].decode()
    nv = int(head.split("element vertex ")[1].split()[0])
    nf = int(head.split("element face ")[1].split()[0])
    vt = "<f8" if "property double x" in head else "<f4"
    verts = np.frombuffer(data, dtype=vt, count=3 * nv, offset=end).reshape(nv, 3).astype(np.float64)
    off = end + 3 * nv * np.dtype(vt).itemsize
    idx = "<u4" if "uint vertex_indices" in head else "<i4"
    rec = np.frombuffer(data, dtype=[("n", "u1"), ("v", idx, (3,))], count=nf, offset=off)
    assert (rec["n"] == 3).all(), "triangles only"
    return verts, rec["v"].astype(np.int64)


def volume(verts, tris):
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def timed(cmd):
    """(wall s, peak RSS bytes, stdout) of one process under GNU time."""
    t0 = time.perf_counter()
    p = subprocess.run(["/usr/bin/time", "-f", "%M"] + cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    rss = int(p.stderr.strip().splitlines()[-1]) * 1024 if p.stderr.strip() else 0
    return wall, rss, p.returncode, p.stdout, p.stderr


def scan_solids(a, work):
    """Two orgmesh scan solids of about a.triangles triangles each, axes z and x."""
    # A quad grid of R x C cells triangulated: 2 R C triangles (plus the caps' fans).
    cols = int(math.sqrt(a.triangles / 2 * 1.5))
    rows = int(a.triangles / 2 / cols)
    z = np.arange(rows) * (40.0 / rows)
    t = np.arange(cols) * (2 * np.pi / cols)
    r = 15.0 + 3.0 * np.sin(np.pi * z / 40.0)[:, None] + 1.5 * np.cos(3 * t)[None, :] + 0.2 * np.sin(17 * t[None, :] + z[:, None] / 3)
    npy = os.path.join(work, "scan.npy")
    np.save(npy, r.astype(np.float64))
    with open(os.path.join(work, "scan.json"), "w") as f:
        json.dump({"z_step": 40.0 / rows, "z0": -20.0}, f)
    a_ply = os.path.join(work, "a.ply")
    subprocess.run([a.bin, "reconstruct", npy, "-o", a_ply, "--max-samples", "1G", "--max-vertices", "1G", "--max-faces", "1G", "--quiet"], check=True)
    v, f = read_ply(a_ply)
    # B: the axes turned (x, y, z) -> (z, x, y), an even permutation (orientation kept), and
    # moved so the two cross off centre.
    vb = v[:, [2, 0, 1]] + np.array([2.0, 1.0, -0.5])
    b_ply = os.path.join(work, "b.ply")
    write_ply(b_ply, vb, f)
    return a_ply, b_ply, rows, cols, len(f)


MANIFOLD_RUN = r"""
import sys, time, json, resource
import numpy as np
sys.path.insert(0, sys.argv[1])
from boolean_compare import read_ply, write_ply
import manifold3d as m3d
op, a, b, out = sys.argv[2:6]
va, fa = read_ply(a); vb, fb = read_ply(b)
t0 = time.perf_counter()
A = m3d.Manifold(m3d.Mesh64(vert_properties=va, tri_verts=fa.astype(np.uint64)))
B = m3d.Manifold(m3d.Mesh64(vert_properties=vb, tri_verts=fb.astype(np.uint64)))
t1 = time.perf_counter()
R = {"union": A + B, "intersect": A ^ B, "subtract": A - B}[op]
m = R.to_mesh64()
t2 = time.perf_counter()
v = np.asarray(m.vert_properties)[:, :3]; f = np.asarray(m.tri_verts).astype(np.int64)
write_ply(out, v, f)
st = [str(x.status()).split(".")[-1] for x in (A, B, R)]
print(json.dumps({"status": "ok" if all(x == "NoError" for x in st) else "/".join(st), "volume": R.volume(), "triangles": len(f), "genus": R.genus(), "load_s": t1 - t0, "op_s": t2 - t1}))
"""


def cuboid(lo, hi):
    p = np.array([[hi[0] if k & 1 else lo[0], hi[1] if k & 2 else lo[1], hi[2] if k & 4 else lo[2]] for k in range(8)], dtype=float)
    quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]]
    tris = [[q[0], q[1], q[2]] for q in quads] + [[q[0], q[2], q[3]] for q in quads]
    return p, np.array(tris)


CASES = [
    # name, A, B, op, exact volume
    ("identical ∪", ([0, 0, 0], [1, 2, 3]), ([0, 0, 0], [1, 2, 3]), "union", 6.0),
    ("identical ∩", ([0, 0, 0], [1, 2, 3]), ([0, 0, 0], [1, 2, 3]), "intersect", 6.0),
    ("identical − (empty)", ([0, 0, 0], [1, 2, 3]), ([0, 0, 0], [1, 2, 3]), "subtract", 0.0),
    ("touching ∪", ([0, 0, 0], [1, 1, 1]), ([1, 0, 0], [2, 1, 1]), "union", 2.0),
    ("touching ∩ (empty)", ([0, 0, 0], [1, 1, 1]), ([1, 0, 0], [2, 1, 1]), "intersect", 0.0),
    ("coplanar ∪", ([0, 0, 0], [2, 2, 2]), ([1, 0, 0], [3, 2, 2]), "union", 12.0),
    ("coplanar ∩", ([0, 0, 0], [2, 2, 2]), ([1, 0, 0], [3, 2, 2]), "intersect", 4.0),
    ("coplanar −", ([0, 0, 0], [2, 2, 2]), ([1, 0, 0], [3, 2, 2]), "subtract", 4.0),
    ("disjoint ∪", ([0, 0, 0], [1, 1, 1]), ([5, 5, 5], [6, 7, 8]), "union", 7.0),
    ("disjoint ∩ (empty)", ([0, 0, 0], [1, 1, 1]), ([5, 5, 5], [6, 7, 8]), "intersect", 0.0),
    ("nested − (cavity)", ([0, 0, 0], [4, 4, 4]), ([1, 1, 1], [2, 2, 2]), "subtract", 63.0),
    ("nested ∩", ([0, 0, 0], [4, 4, 4]), ([1, 1, 1], [2, 2, 2]), "intersect", 1.0),
]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--triangles", type=int, default=1_000_000)
    ap.add_argument("--work", default="target/boolean-bench")
    ap.add_argument("--command-line", default="benches/boolean")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    here = os.path.dirname(os.path.abspath(__file__))
    runner = os.path.join(a.work, "manifold_run.py")
    with open(runner, "w") as f:
        f.write(MANIFOLD_RUN)
    started = time.strftime("%Y-%m-%d %H:%M")
    t_start = time.perf_counter()
    failures = []

    a_ply, b_ply, rows, cols, ntri = scan_solids(a, a.work)
    va, fa = read_ply(a_ply)
    vb, fb = read_ply(b_ply)
    vol_a, vol_b = volume(va, fa), volume(vb, fb)
    print("inputs: %d triangles each (%d x %d grid), volumes %.6f, %.6f" % (ntri, rows, cols, vol_a, vol_b))
    rows_out = []
    vols = {}
    for tool in ("orgmesh", "orgmesh (no self-intersection test)", "manifold3d"):
        for op in ("union", "intersect", "subtract"):
            out = os.path.join(a.work, "%s-%s.ply" % (tool.split()[0], op))
            if tool.startswith("orgmesh"):
                cmd = [a.bin, "boolean", a_ply, b_ply, "--op", op, "-o", out, "--json", "--max-vertices", "1G", "--max-faces", "1G", "--max-bytes", "64G"]
                if "no self" in tool:
                    cmd.append("--no-self-intersection-test")
                wall, rss, rc, so, se = timed(cmd)
                if rc != 0:
                    failures.append("%s %s: exit %d: %s" % (tool, op, rc, se.strip()[-400:]))
                    rows_out.append((tool, op, wall, rss, None, None, "exit %d" % rc, ""))
                    continue
                rep = json.loads(so)
                vol, tris, cond = rep["result"]["volume"], rep["result"]["triangles"], rep["result"]["condition"]
                note = ""
            else:
                wall, rss, rc, so, se = timed([sys.executable, runner, here, op, a_ply, b_ply, out])
                if rc != 0:
                    failures.append("%s %s: exit %d: %s" % (tool, op, rc, se.strip()[-400:]))
                    rows_out.append((tool, op, wall, rss, None, None, "exit %d" % rc, ""))
                    continue
                rep = json.loads(so.strip().splitlines()[-1])
                vol, tris, cond = rep["volume"], rep["triangles"], rep["status"]
                note = "load %.2f s, op %.2f s" % (rep["load_s"], rep["op_s"])
            # Each output's volume recomputed here from its file.
            v, f = read_ply(out)
            vol_file = volume(v, f) if len(f) else 0.0
            vols[(tool, op)] = vol_file
            rows_out.append((tool, op, wall, rss, vol_file, tris, cond, note))
            print("%s %s: %.2f s, %.0f MiB, volume %.6f, %s %s" % (tool, op, wall, rss / MIB, vol_file, cond, note))
            os.remove(out)

    ident = {}
    for tool in ("orgmesh", "orgmesh (no self-intersection test)", "manifold3d"):
        if all((tool, op) in vols for op in ("union", "intersect", "subtract")):
            u, i, d = vols[(tool, "union")], vols[(tool, "intersect")], vols[(tool, "subtract")]
            ident[tool] = (abs(u + i - vol_a - vol_b) / (vol_a + vol_b), abs(d + i - vol_a) / vol_a)

    # Degenerate operands.
    case_rows = []
    for name, (alo, ahi), (blo, bhi), op, want in CASES:
        pa, ta = cuboid(alo, ahi)
        pb, tb = cuboid(blo, bhi)
        fa_, fb_ = os.path.join(a.work, "ca.ply"), os.path.join(a.work, "cb.ply")
        write_ply(fa_, pa, ta)
        write_ply(fb_, pb, tb)
        res = []
        for tool in ("orgmesh", "manifold3d"):
            out = os.path.join(a.work, "case.ply")
            if tool == "orgmesh":
                wall, rss, rc, so, se = timed([a.bin, "boolean", fa_, fb_, "--op", op, "-o", out, "--json"])
                ok_run = rc == 0
                cond = json.loads(so)["result"]["condition"] if ok_run else se.strip().splitlines()[-1][:120]
            else:
                wall, rss, rc, so, se = timed([sys.executable, runner, here, op, fa_, fb_, out])
                ok_run = rc == 0
                cond = json.loads(so.strip().splitlines()[-1])["status"] if ok_run else se.strip().splitlines()[-1][:120]
            if ok_run:
                v, f = read_ply(out)
                got = volume(v, f) if len(f) else 0.0
                good = abs(got - want) <= 1e-9 * max(1.0, want)
                res.append(("%.6g" % got, cond, good))
                os.remove(out)
            else:
                res.append(("—", cond, False))
        if not res[0][2]:
            failures.append("orgmesh case %s: %s" % (name, res[0]))
        case_rows.append((name, want, res))
        print("case %s: want %g: orgmesh %s, manifold3d %s" % (name, want, res[0], res[1]))

    minutes = (time.perf_counter() - t_start) / 60
    L = []
    L.append("# General Booleans: the library measured\n")
    L.append("Generated by `%s` on %s (%.0f min); do not edit by hand, rerun it.\n" % (a.command_line, started, minutes))
    L.append("`orgmesh boolean A B --op union|intersect|subtract` (library: `src/solid/general.rs`) runs "
             "[boolmesh](https://github.com/komietty/boolmesh) 0.2 (pure Rust, MPL-2.0, after Manifold's algorithm) "
             "between two solids that share no axis; same-axis operands keep the exact per-ray interval path "
             "(`fragment`, docs/RESTORATION.md). Both operands are checked as solids first "
             "(closed, oriented, vertex-manifold, positive volume, no self-intersection) and so is the result; "
             "a failure is an error naming the operand or the operation, an empty result is a file with no faces.\n")
    L.append("## Why boolmesh\n")
    L.append("| candidate | language, build | licence | robustness (cases below) | speed at ~1 M triangles |")
    L.append("| --- | --- | --- | --- | --- |")
    L.append("| **boolmesh 0.2** (chosen) | pure Rust, `cargo` only (glam) | MPL-2.0 (file-level copyleft: using it as a crate leaves orgmesh's licence free) | %d of %d exact | this page |" % (sum(1 for c in case_rows if c[2][0][2]), len(case_rows)))
    L.append("| Manifold (C++; `manifold-rs` binds it) | C++17, needs cmake, ninja, g++ at build time; f32 in `manifold-rs` | Apache-2.0 | %d of %d exact (its Python wheel, measured here as the reference) | this page |" % (sum(1 for c in case_rows if c[2][1][2]), len(case_rows)))
    L.append("")
    L.append("Manifold is the reference for robustness and speed; binding it would add a C++ toolchain to every "
             "build and, through `manifold-rs`, float32 coordinates (a scan solid's coordinates need f64: "
             "docs/DESIGN.md on float32). boolmesh keeps the build pure Rust and f64, and this page measures "
             "what that costs against Manifold on the same inputs. It is not as robust as Manifold where "
             "operands nearly coincide: on multi-axis scan merges it welds touching parts and leaves faces "
             "folded a few 1e-9 wide, which the adapter repairs or retries with a nudged operand "
             "(docs/MULTI-AXIS.md, \"The general Boolean under a merge\").\n")
    L.append("## Two scan solids about perpendicular axes\n")
    L.append("A: `orgmesh reconstruct` of r(θ, z) = 15 + 3 sin(πz/40) + 1.5 cos 3θ + 0.2 sin(17θ + z/3) on a %d × %d grid "
             "(z ∈ [−20, 20)), %s triangles, volume %.6f. B: A with its axes turned (x, y, z) → (z, x, y) and moved by (2, 1, −0.5), "
             "volume %.6f. Whole processes (reading, checks, the operation, writing binary PLY), wall time and peak RSS "
             "(GNU time); volumes recomputed from each output file.\n" % (rows, cols, format(ntri, ","), vol_a, vol_b))
    L.append("| tool | op | wall s | peak RSS MiB | result volume | triangles | condition / status | notes |")
    L.append("| --- | --- | ---: | ---: | ---: | ---: | --- | --- |")
    for tool, op, wall, rss, vol, tris, cond, note in rows_out:
        L.append("| %s | %s | %.2f | %.0f | %s | %s | %s | %s |" % (tool, op, wall, rss / MIB, "—" if vol is None else "%.6f" % vol, "—" if tris is None else format(tris, ","), cond, note))
    L.append("")
    L.append("Inclusion–exclusion, relative: |vol(A∪B) + vol(A∩B) − vol(A) − vol(B)| / (vol(A) + vol(B)) and |vol(A−B) + vol(A∩B) − vol(A)| / vol(A):\n")
    L.append("| tool | ∪ + ∩ | − + ∩ | ≤ 1e-6 |")
    L.append("| --- | ---: | ---: | --- |")
    for tool, (e1, e2) in ident.items():
        ok = e1 <= 1e-6 and e2 <= 1e-6
        if tool.startswith("orgmesh") and not ok:
            failures.append("%s: identity %.3g, %.3g" % (tool, e1, e2))
        L.append("| %s | %.2e | %.2e | %s |" % (tool, e1, e2, "yes" if ok else "**no**"))
    L.append("")
    L.append("## Degenerate operands (cuboids, exact volumes)\n")
    L.append("| case | exact volume | orgmesh volume | orgmesh condition | manifold3d volume | manifold3d status |")
    L.append("| --- | ---: | ---: | --- | ---: | --- |")
    for name, want, res in case_rows:
        (ov, oc, og), (mv, mc, mg) = res
        L.append("| %s | %g | %s%s | %s | %s%s | %s |" % (name, want, ov, "" if og else " **(wrong)**", oc, mv, "" if mg else " **(wrong)**", mc))
    L.append("")
    L.append("## Failures\n")
    L.extend(["- " + f for f in failures] or ["None."])
    L.append("")
    with open(a.out, "w") as f:
        f.write("\n".join(L))
    print("report: %s" % a.out)
    print("boolean bench: %d failures" % len(failures))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
