#!/usr/bin/env python3
"""check_step_smooth.py [--raw | --freecad | --cadquery | --all] PATH...: smooth STEP judged.

PATH is a NAME.step or a folder of them; each has NAME.expect.json beside it (written by
`cargo run --release --example smooth_step`): "volume" (the B-rep's own exact quadrature),
"solids", "faces".

--raw (default; any python3 with numpy): our own reading of the file, because OCCT re-orients
wrongly oriented faces on import and so cannot be the only referee:
  * every EDGE_CURVE of the CLOSED_SHELL is used by exactly two ORIENTED_EDGEs, in opposite
    effective directions (EDGE_CURVE start/end, flipped by ORIENTED_EDGE and FACE_BOUND
    orientation), and every loop is a closed chain of vertices;
  * every face's normal agrees with its loop winding: the face's vector area from its surface
    (the integral of S_u x S_v over the patch, or the PLANE normal, flipped by same_sense)
    points the way of the vector area of its loops (1/2 of the loop integral of x cross dx, from
    the edge curves), and for B-spline faces the two agree in size (Stokes);
  * the faces are outward: the divergence-theorem volume integral of (x - x0) n_x, of
    (y - y0) n_y and of (z - z0) n_z (x0, y0, z0 off the solid's bounding box, so that every
    face of non-zero area carries flux in one of them) each equal the expected volume to 1e-6.
--freecad (Debian's /usr/bin/python3 with freecad-python3, OCCT 7.6): Part.read gives one
  solid, isValid(), closed shells, read time; Shape.Volume only within 1e-2 of the expected, a
  sanity bound: FreeCAD 0.20 offers OCCT's default volume integration only, which errs by
  -2e-6 to +5e-3 on these files (measured: +4.6e-3 on a scene-mode vase, whose rational
  cylinder it integrates worst); the exact volume check is --cadquery's.
--cadquery (the cadquery venv, OCCT 7.9): importers.importStep, one valid solid, volume by
  BRepGProp.VolumeProperties with a 1e-9 tolerance within 1e-6, read time.
--selftest FILE.step (with numpy): each planted fault in a good file (a face's same_sense
  flipped, a face bound's orientation flipped, one oriented edge reversed, a cap plane's normal
  reversed, one face inverted whole, every face inverted) must fail the raw check, and the file itself must pass.
--all: runs the three, each with its interpreter (RAW_PYTHON, default this one; FREECAD_PYTHON,
  default /usr/bin/python3; CAD_PYTHON, default verify/.venv-cad/bin/python).
Prints one line per file and `check_step_smooth[_mode]: N passed, M failed`; exit 1 on a failure.
"""
import glob
import json
import os
import re
import subprocess
import sys
import time

RAW_VOL_TOL = 1e-6
FREECAD_VOL_TOL = 1e-2
CADQUERY_VOL_TOL = 1e-6


def step_files(paths):
    out = []
    for p in paths:
        if os.path.isdir(p):
            out += sorted(glob.glob(os.path.join(p, "*.step")) + glob.glob(os.path.join(p, "*.stp")))
        else:
            out.append(p)
    return out


def expect_of(path):
    e = os.path.splitext(path)[0] + ".expect.json"
    return json.load(open(e)) if os.path.exists(e) else None


def rel(a, b):
    return abs(a / b - 1.0) if b else float("inf")


# ---------------------------------------------------------------------------------------------
# Raw STEP: records, parameters


def records(text):
    """id -> (TYPE, params) or id -> {TYPE: params} for complex entities."""
    data = text[text.index("DATA;") + 5:text.rindex("ENDSEC;")]
    out = {}
    for rec in split_top(data):
        m = re.match(r"#(\d+)\s*=\s*(.*)$", rec, re.S)
        if not m:
            continue
        body = m.group(2).strip()
        val, _ = parse_value(body, 0)
        out[int(m.group(1))] = val
    return out


def split_top(data):
    out, start, in_str, i = [], 0, False, 0
    while i < len(data):
        c = data[i]
        if in_str:
            if c == "'":
                if data[i + 1:i + 2] == "'":
                    i += 1
                else:
                    in_str = False
        elif c == "'":
            in_str = True
        elif c == ";":
            out.append(data[start:i].strip())
            start = i + 1
        i += 1
    return out


TOKEN = re.compile(r"\s*(#\d+|'(?:[^']|'')*'|\.[A-Z_]+\.|[A-Z_][A-Z0-9_]*|[-+0-9.][-+0-9.Ee]*|\*|\$|\(|\)|,)")


def parse_value(s, i):
    """Parses one value at s[i:]: ('TYPE', [args]) for TYPE(...), a list for (...), {TYPE: args}
    for a complex entity ( A(...) B(...) ), refs as ('#', n), numbers as float."""
    m = TOKEN.match(s, i)
    if not m:
        raise ValueError("bad STEP near %r" % s[i:i + 40])
    tok, i = m.group(1), m.end()
    if tok == "(":
        # A list, or a complex entity (a sequence of TYPE(...) without commas).
        items, complex_ = [], {}
        while True:
            m = TOKEN.match(s, i)
            if m.group(1) == ")":
                return (complex_ if complex_ and not items else items), m.end()
            if m.group(1) == ",":
                i = m.end()
                continue
            v, i = parse_value(s, i)
            if isinstance(v, tuple) and v[0] not in ("#", "str", "enum") and not items:
                complex_[v[0]] = v[1]
            else:
                items.append(v)
    if tok.startswith("#"):
        return ("#", int(tok[1:])), i
    if tok.startswith("'"):
        return ("str", tok[1:-1]), i
    if tok.startswith("."):
        return ("enum", tok[1:-1]), i
    if tok in ("*", "$"):
        return None, i
    if re.match(r"[A-Z_]", tok):
        m = TOKEN.match(s, i)
        if m and m.group(1) == "(":
            args, i = parse_value(s, i)
            if isinstance(args, dict):  # TYPE( complex ) never happens; keep as list
                args = [args]
            return (tok, args), i
        return ("enum", tok), i
    return float(tok), i


def ref(v):
    assert v[0] == "#", v
    return v[1]


# ---------------------------------------------------------------------------------------------
# Geometry: B-spline bases (numpy), curves, surfaces


def expand_knots(mults, knots):
    out = []
    for m, k in zip(mults, knots):
        out += [k] * int(m)
    return out


def basis(knots, p, t, deriv=False):
    """Basis matrix N (len(t) x n) of degree p at params t (and its derivative)."""
    import numpy as np
    U = np.asarray(knots, float)
    t = np.asarray(t, float)
    n = len(U) - p - 1
    lo, hi = U[p], U[n]
    tt = np.clip(t, lo, hi)
    # Degree 0: the half-open spans, the last closed.
    N = np.zeros((len(tt), len(U) - 1))
    for i in range(len(U) - 1):
        if U[i + 1] > U[i]:
            N[:, i] = (tt >= U[i]) & (tt < U[i + 1])
    last = max(i for i in range(len(U) - 1) if U[i + 1] > U[i] and U[i + 1] <= hi)
    N[tt >= hi, :] = 0.0
    N[tt >= hi, last] = 1.0
    prev = N
    for d in range(1, p + 1):
        m = len(U) - d - 1
        M = np.zeros((len(tt), m))
        for i in range(m):
            a = U[i + d] - U[i]
            b = U[i + d + 1] - U[i + 1]
            if a > 0:
                M[:, i] += (tt - U[i]) / a * prev[:, i]
            if b > 0:
                M[:, i] += (U[i + d + 1] - tt) / b * prev[:, i + 1]
        if d == p and deriv:
            D = np.zeros((len(tt), m))
            for i in range(m):
                a = U[i + d] - U[i]
                b = U[i + d + 1] - U[i + 1]
                if a > 0:
                    D[:, i] += d / a * prev[:, i]
                if b > 0:
                    D[:, i] -= d / b * prev[:, i + 1]
            return M, D
        prev = M
    if deriv:
        return prev, np.zeros_like(prev)
    return prev


def gauss_nodes(knots, per_span, lo=None, hi=None):
    """Gauss-Legendre nodes and weights over every knot interval of [lo, hi]."""
    import numpy as np
    x, w = np.polynomial.legendre.leggauss(per_span)
    ks = sorted(set(knots))
    lo = ks[0] if lo is None else lo
    hi = ks[-1] if hi is None else hi
    ts, ws = [], []
    for a, b in zip(ks[:-1], ks[1:]):
        if a >= lo and b <= hi and b > a:
            ts.append(0.5 * (a + b) + 0.5 * (b - a) * x)
            ws.append(0.5 * (b - a) * w)
    return np.concatenate(ts), np.concatenate(ws)


class Model:
    def __init__(self, text):
        self.r = records(text)

    def typ(self, i):
        v = self.r[i]
        return "COMPLEX" if isinstance(v, dict) else v[0]

    def point(self, i):
        import numpy as np
        t, a = self.r[i]
        assert t == "CARTESIAN_POINT", t
        return np.array(a[1], float)

    def direction(self, i):
        import numpy as np
        return np.array(self.r[i][1][1], float)

    def vertex(self, i):
        t, a = self.r[i]
        assert t == "VERTEX_POINT"
        return self.point(ref(a[1]))

    def bspline_surface(self, i):
        """(deg_u, deg_v, P (nu x nv x 3), W (nu x nv) or None, U knots, V knots)."""
        import numpy as np
        v = self.r[i]
        if isinstance(v, dict):
            bs, bk, rb = v["B_SPLINE_SURFACE"], v["B_SPLINE_SURFACE_WITH_KNOTS"], v["RATIONAL_B_SPLINE_SURFACE"]
            du, dv, grid = int(bs[0]), int(bs[1]), bs[2]
            um, vm, uk, vk = bk[0], bk[1], bk[2], bk[3]
            W = np.array(rb[0], float)
        else:
            t, a = v
            assert t == "B_SPLINE_SURFACE_WITH_KNOTS", t
            du, dv, grid = int(a[1]), int(a[2]), a[3]
            um, vm, uk, vk = a[8], a[9], a[10], a[11]
            W = None
        P = np.array([[self.point(ref(c)) for c in row] for row in grid])
        return du, dv, P, W, expand_knots(um, uk), expand_knots(vm, vk)

    def curve_samples(self, i, t0, t1, n=16):
        """Points and derivatives along a curve (Gauss nodes per knot span), for the loop integral
        of x cross dx; returns (X, dX, weights) over [t0, t1] of the curve's parameter."""
        import numpy as np
        v = self.r[i]
        if not isinstance(v, dict) and v[0] == "LINE":
            p = self.point(ref(v[1][1]))
            vec = self.r[ref(v[1][2])][1]
            d = self.direction(ref(vec[1])) * vec[2]
            x, w = np.polynomial.legendre.leggauss(n)
            t = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x
            return p + t[:, None] * d, np.tile(d, (n, 1)), 0.5 * (t1 - t0) * w
        if isinstance(v, dict):
            bs, bk = v["B_SPLINE_CURVE"], v["B_SPLINE_CURVE_WITH_KNOTS"]
            p, pts, mults, knots = int(bs[0]), bs[1], bk[0], bk[1]
            W = np.array(v["RATIONAL_B_SPLINE_CURVE"][0], float)
        else:
            t, a = v
            assert t == "B_SPLINE_CURVE_WITH_KNOTS", t
            p, pts, mults, knots = int(a[1]), a[2], a[6], a[7]
            W = None
        P = np.array([self.point(ref(c)) for c in pts])
        U = expand_knots(mults, knots)
        t, w = gauss_nodes(U, p + 2 if W is None else 24, t0, t1)
        N, D = basis(U, p, t, deriv=True)
        if W is None:
            return N @ P, D @ P, w
        h = N @ (P * W[:, None])
        hw = N @ W
        dh = D @ (P * W[:, None])
        dw = D @ W
        X = h / hw[:, None]
        return X, (dh - X * dw[:, None]) / hw[:, None], w

    def curve_range(self, i):
        v = self.r[i]
        if isinstance(v, dict):
            bk = v["B_SPLINE_CURVE_WITH_KNOTS"]
            return bk[1][0], bk[1][-1]
        t, a = v
        if t == "B_SPLINE_CURVE_WITH_KNOTS":
            return a[7][0], a[7][-1]
        return None


def raw_check(path, exp):
    """Failure reasons of our own reading, and figures."""
    import numpy as np
    text = open(path, encoding="latin-1").read()
    reasons = []
    if "AUTOMOTIVE_DESIGN" not in text.split("DATA;")[0]:
        reasons.append("header does not name AUTOMOTIVE_DESIGN")
    if "FACE_SURFACE(" in text:
        reasons.append("FACE_SURFACE entities (AP214 wants ADVANCED_FACE)")
    m = Model(text)
    breps = [i for i in m.r if m.typ(i) == "MANIFOLD_SOLID_BREP"]
    if exp and len(breps) != exp.get("solids", 1):
        reasons.append("%d solids, expected %d" % (len(breps), exp.get("solids", 1)))
    allpts = np.array([m.point(i) for i in m.r if m.typ(i) == "CARTESIAN_POINT"])
    origin = allpts.min(axis=0) - (allpts.max(axis=0) - allpts.min(axis=0)) * 0.37 - 1.0
    vols = np.zeros(3)
    faces_seen = 0
    for b in breps:
        shell = ref(m.r[b][1][1])
        faces = [ref(f) for f in m.r[shell][1][1]]
        faces_seen += len(faces)
        uses = {}
        for f in faces:
            t, a = m.r[f]
            if t != "ADVANCED_FACE":
                reasons.append("face #%d is %s" % (f, t))
                continue
            sense = a[3][1] == "T"
            surf = ref(a[2])
            loop_area = np.zeros(3)
            loop = []
            for bd in a[1]:
                bt, ba = m.r[ref(bd)]
                borient = ba[2][1] == "T"
                lt, la = m.r[ref(ba[1])]
                if lt != "EDGE_LOOP":
                    reasons.append("face #%d bound is %s" % (f, lt))
                    continue
                chain = []
                oes = [ref(x) for x in la[1]]
                if not borient:
                    oes = oes[::-1]
                for oe in oes:
                    ot, oa = m.r[oe]
                    ec = ref(oa[3])
                    forward = (oa[4][1] == "T") == borient
                    et, ea = m.r[ec]
                    v0, v1, curve, esense = ref(ea[1]), ref(ea[2]), ref(ea[3]), ea[4][1] == "T"
                    if not esense:
                        reasons.append("edge #%d has same_sense .F. (not handled)" % ec)
                    uses.setdefault(ec, []).append(forward)
                    chain.append((v0, v1) if forward else (v1, v0))
                    # Samples of the edge for the loop integrals, in the loop's direction.
                    rng = m.curve_range(curve)
                    if rng is None:  # a LINE: from vertex to vertex
                        P0, P1 = m.vertex(v0), m.vertex(v1)
                        x, w = np.polynomial.legendre.leggauss(4)
                        t = 0.5 + 0.5 * x
                        X, dX, w = P0 + t[:, None] * (P1 - P0), np.tile(P1 - P0, (4, 1)), 0.5 * w
                    else:
                        X, dX, w = m.curve_samples(curve, rng[0], rng[1])
                    if not forward:
                        dX = -dX
                    loop.append((X, dX, w))
                    loop_area += 0.5 * (np.cross(X, dX) * w[:, None]).sum(axis=0)
                for k in range(len(chain)):
                    if chain[k][1] != chain[(k + 1) % len(chain)][0]:
                        reasons.append("face #%d: loop is not a closed chain" % f)
                        break
            st = m.typ(surf)
            if st == "PLANE":
                ax = m.r[ref(m.r[surf][1][1])][1]
                p0, nrm = m.point(ref(ax[1])), m.direction(ref(ax[2]))
                nrm = nrm / np.linalg.norm(nrm) * (1 if sense else -1)
                area = float(loop_area @ nrm)
                if not area > 0 or np.linalg.norm(loop_area - area * nrm) > 1e-6 * abs(area):
                    reasons.append("planar face #%d: loop winding disagrees with its normal (%.3e along it)" % (f, area))
                # First moments of the planar region (Green's theorem in plane coordinates s, t
                # with e1 x e2 = n): A = 1/2 loop(s dt - t ds), int s dA = 1/2 loop s^2 dt,
                # int t dA = -1/2 loop t^2 ds; then int x dA = A p0 + e1 int s + e2 int t.
                e1 = np.cross(nrm, [1.0, 0, 0] if abs(nrm[0]) < 0.9 else [0, 1.0, 0])
                e1 /= np.linalg.norm(e1)
                e2 = np.cross(nrm, e1)
                ms = mt = 0.0
                for X, dX, w in loop:
                    q = X - p0
                    s_, t_, ds, dt = q @ e1, q @ e2, dX @ e1, dX @ e2
                    ms += 0.5 * (s_ * s_ * dt * w).sum()
                    mt += -0.5 * (t_ * t_ * ds * w).sum()
                first = area * p0 + e1 * ms + e2 * mt
                vols += (first - origin * area) * nrm
            elif st in ("B_SPLINE_SURFACE_WITH_KNOTS", "COMPLEX"):
                du, dv, P, W, U, V = m.bspline_surface(surf)
                # Polynomial patches: exact; rational ones (the cut-off cylinder): 24 nodes a span.
                tu, wu = gauss_nodes(U, du + 3 if W is None else 24)
                tv, wv = gauss_nodes(V, dv + 3 if W is None else 24)
                Nu, Du = basis(U, du, tu, True)
                Nv, Dv = basis(V, dv, tv, True)
                def ev(A, B, C):  # sum_ij A[a,i] C[i,j,...] B[b,j] by matrix products
                    if C.ndim == 2:
                        return A @ C @ B.T
                    return np.stack([A @ C[:, :, k] @ B.T for k in range(C.shape[2])], axis=2)
                if W is None:
                    S, Su, Sv = ev(Nu, Nv, P), ev(Du, Nv, P), ev(Nu, Dv, P)
                else:
                    H = P * W[:, :, None]
                    h, hw = ev(Nu, Nv, H), ev(Nu, Nv, W)
                    hu, hwu = ev(Du, Nv, H), ev(Du, Nv, W)
                    hv, hwv = ev(Nu, Dv, H), ev(Nu, Dv, W)
                    S = h / hw[..., None]
                    Su = (hu - S * hwu[..., None]) / hw[..., None]
                    Sv = (hv - S * hwv[..., None]) / hw[..., None]
                n = np.cross(Su, Sv) * (1 if sense else -1)
                wgt = wu[:, None] * wv[None, :]
                vec_area = (n * wgt[..., None]).sum(axis=(0, 1))
                scale = (np.linalg.norm(n, axis=2) * wgt).sum()
                if not vec_area @ loop_area > 0 or np.linalg.norm(vec_area - loop_area) > 1e-6 * scale:
                    reasons.append("B-spline face #%d: surface normal disagrees with loop winding (|surface - loop| %.3e of %.3e)"
                                   % (f, np.linalg.norm(vec_area - loop_area), scale))
                vols += ((S - origin) * n * wgt[..., None]).sum(axis=(0, 1))
            else:
                reasons.append("face #%d: surface %s not handled" % (f, st))
        for ec, fw in uses.items():
            if len(fw) != 2 or fw[0] == fw[1]:
                reasons.append("edge #%d used %d times (%s)" % (ec, len(fw), fw))
                break
    if exp and faces_seen != exp.get("faces", faces_seen):
        reasons.append("%d faces, expected %d" % (faces_seen, exp["faces"]))
    if exp and "volume" in exp:
        for k, v in zip("xyz", vols):
            if not rel(v, exp["volume"]) <= RAW_VOL_TOL:
                reasons.append("divergence volume (%s) %.9g vs expected %.9g (%.2e): a face is not outward" % (k, v, exp["volume"], rel(v, exp["volume"])))
    return reasons, "faces %d, volume %.9g (x/y/z spread %.1e)" % (faces_seen, vols.mean(), (vols.max() - vols.min()) / abs(vols.mean()))


# ---------------------------------------------------------------------------------------------
# OCCT


def freecad_check(path, exp):
    sys.path.append("/usr/lib/freecad-python3/lib")
    import FreeCAD  # noqa: F401  (before Part)
    import Part
    t = time.time()
    shape = Part.read(path)
    dt = time.time() - t
    reasons = []
    if len(shape.Solids) != 1:
        reasons.append("%d solids" % len(shape.Solids))
    if not shape.isValid():
        reasons.append("not isValid()")
    if not all(s.isClosed() for s in shape.Shells):
        reasons.append("open shell")
    v = shape.Volume
    if exp and not rel(v, exp["volume"]) <= FREECAD_VOL_TOL:
        reasons.append("volume %.9g vs %.9g (%.2e)" % (v, exp["volume"], rel(v, exp["volume"])))
    return reasons, "read %.2f s, %d faces, volume %.9g (%+.2e)" % (dt, len(shape.Faces), v, v / exp["volume"] - 1 if exp else 0.0)


def cadquery_check(path, exp):
    import cadquery as cq
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    t = time.time()
    wp = cq.importers.importStep(path)
    dt = time.time() - t
    reasons = []
    solids = wp.solids().vals()
    if len(solids) != 1:
        reasons.append("%d solids" % len(solids))
    shape = wp.val()
    if not shape.isValid():
        reasons.append("not isValid()")
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape.wrapped, props, 1e-9)
    v = props.Mass()
    if exp and not rel(v, exp["volume"]) <= CADQUERY_VOL_TOL:
        reasons.append("volume %.9g vs %.9g (%.2e)" % (v, exp["volume"], rel(v, exp["volume"])))
    return reasons, "read %.2f s, volume %.9g (%+.2e)" % (dt, v, v / exp["volume"] - 1 if exp else 0.0)


def plant(text, what):
    """The file with one fault planted (the first match of each pattern)."""
    if what == "face same_sense":
        return re.sub(r"(ADVANCED_FACE\('', \([^)]*\), #\d+, )\.T\.", r"\1.F.", text, count=1)
    if what == "bound orientation":
        return re.sub(r"(FACE_BOUND\('', #\d+, )\.T\.", r"\1.F.", text, count=1)
    if what == "oriented edge":
        return re.sub(r"(ORIENTED_EDGE\('', \*, \*, #\d+, )\.T\.", r"\1.F.", text, count=1)
    if what == "plane normal":
        m = re.search(r"PLANE\('', #(\d+)\)", text)
        ax = re.search(r"#%s = AXIS2_PLACEMENT_3D\('', #\d+, #(\d+)" % m.group(1), text)
        d = ax.group(1)
        return re.sub(r"(#%s = DIRECTION\('', \()([^)]*)\)" % d,
                      lambda g: g.group(1) + ", ".join(repr(-float(x)) for x in g.group(2).split(",")) + ")", text, count=1)
    if what == "face inverted":  # normal and winding flipped together: inward, yet consistent
        t = plant(text, "face same_sense")
        return plant(t, "bound orientation")
    if what == "solid inverted":  # every face inverted: edges and windings all consistent
        t = re.sub(r"(ADVANCED_FACE\('', \([^)]*\), #\d+, )\.T\.", r"\1.F.", text)
        return re.sub(r"(FACE_BOUND\('', #\d+, )\.T\.", r"\1.F.", t)
    raise ValueError(what)


def selftest(path):
    import tempfile
    exp = expect_of(path)
    good, _ = raw_check(path, exp)
    ok = not good
    print("%s  unplanted %s" % ("ok  " if ok else "FAIL", "; ".join(good) or "passes"))
    text = open(path, encoding="latin-1").read()
    for what in ("face same_sense", "bound orientation", "oriented edge", "plane normal", "face inverted", "solid inverted"):
        bad = plant(text, what)
        if bad == text:
            print("FAIL %s: nothing to plant" % what)
            ok = False
            continue
        with tempfile.TemporaryDirectory() as d:
            q = os.path.join(d, os.path.basename(path))
            open(q, "w", encoding="latin-1").write(bad)
            reasons, _ = raw_check(q, exp)
        caught = bool(reasons)
        ok &= caught
        print("%s  %s: %s" % ("ok  " if caught else "FAIL", what, (reasons[0] if reasons else "NOT CAUGHT")[:150]))
    n = 7
    print("check_step_smooth_selftest: %d passed, %d failed" % ((n, 0) if ok else (n - 1, 1)))
    return 0 if ok else 1


def main(argv):
    here = os.path.dirname(os.path.abspath(__file__))
    if argv and argv[0] == "--selftest":
        return max(selftest(p) for p in step_files(argv[1:]))
    mode = "raw"
    if argv and argv[0] in ("--raw", "--freecad", "--cadquery", "--all"):
        mode, argv = argv[0][2:], argv[1:]
    if mode == "all":
        pys = {
            "raw": os.environ.get("RAW_PYTHON", sys.executable),
            "freecad": os.environ.get("FREECAD_PYTHON", "/usr/bin/python3"),
            "cadquery": os.environ.get("CAD_PYTHON", os.path.join(here, ".venv-cad", "bin", "python")),
        }
        rc = 0
        for m_, py in pys.items():
            rc |= subprocess.call([py, os.path.abspath(__file__), "--" + m_] + argv)
        return rc
    check = {"raw": raw_check, "freecad": freecad_check, "cadquery": cadquery_check}[mode]
    passed = failed = 0
    for path in step_files(argv):
        exp = expect_of(path)
        try:
            reasons, info = check(path, exp)
        except Exception as e:  # a reader crash is a failure of the file
            reasons, info = ["%s: %s" % (type(e).__name__, e)], ""
        if exp is None:
            reasons.append("no .expect.json beside it")
        if reasons:
            failed += 1
            print("FAIL %s [%s] %s: %s" % (os.path.basename(path), mode, info, "; ".join(reasons)))
        else:
            passed += 1
            print("ok   %s [%s] %s" % (os.path.basename(path), mode, info))
    print("check_step_smooth%s: %d passed, %d failed" % ("" if mode == "raw" else "_" + mode, passed, failed))
    return 1 if failed or not passed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
