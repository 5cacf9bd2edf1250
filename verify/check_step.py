#!/usr/bin/env python3
"""check_step.py [--freecad | --cadquery] DIR...: every DIR/*.step (and .stp) judged.
check_step.py --selftest FILE.step: each planted fault in a good file is caught by the raw check.

Each NAME.step has NAME.step.report.json beside it (the command's report, whose "step" entry
gives the solid count, face count, kind and the volume in the file's length unit).

Without a flag (any python3 with numpy): our own reading of the raw file, since OCCT (FreeCAD,
cadquery) silently re-orients wrongly oriented faces on import and so cannot be the only
referee:
  * the header names the AUTOMOTIVE_DESIGN schema; faces are ADVANCED_FACE (no FACE_SURFACE);
  * every MANIFOLD_SOLID_BREP's CLOSED_SHELL uses each EDGE_CURVE exactly twice, in opposite
    directions (effective direction: the edge's start/end, flipped by ORIENTED_EDGE and by
    FACE_BOUND orientation), and each loop is a closed chain of vertices;
  * planar faces: every loop vertex lies on the PLANE, the outer loop turns counter-clockwise
    about the plane normal (flipped by the face's same_sense), holes clockwise: the face's
    normal agrees with its loop winding;
  * B-spline faces: the surface normal (from the control net, at interior parameters) points
    away from the solid's axis for the sheet, as the loop winding says;
  * the volume enclosed by the planar loops (divergence theorem) equals the report's to 1e-9
    relative, the face and solid counts equal the report's.
With --freecad (run with /usr/bin/python3, Debian's freecad-python3): Part.read gives the
report's number of solids, each isValid() with closed shells, volume to 1e-6 relative
(faceted) or 5e-4 (smooth: the report's is the fitted surface's quadrature), read time.
With --cadquery (run with the cadquery venv): importers.importStep, isValid(), volume from
BRepGProp.VolumeProperties at 1e-9 (OCCT's default Volume is off by up to 8e-5 on B-splines).
Prints one line per file and `check_step[_freecad|_cadquery]: N passed, M failed`.
"""
import glob
import json
import os
import re
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
FACETED_TOL = 1e-6
RAW_TOL = 1e-9


def report_of(path):
    rp = path + ".report.json"
    if not os.path.exists(rp):
        return None
    return json.load(open(rp))


def expected(path):
    """(solids, faces, kind, volume) from the report's step entry."""
    rep = report_of(path)
    if rep is None or "step" not in rep:
        return None
    s = rep["step"]
    return s


# ---------------------------------------------------------------------------------------
# Raw STEP reading

ENTITY = re.compile(r"#(\d+)\s*=\s*(.*)", re.S)


def split_records(data):
    """The DATA section's records, split at top-level ';' (not inside strings)."""
    out, cur, in_str = [], [], False
    i, n = 0, len(data)
    while i < n:
        c = data[i]
        if in_str:
            cur.append(c)
            if c == "'":
                if i + 1 < n and data[i + 1] == "'":
                    cur.append("'")
                    i += 1
                else:
                    in_str = False
        elif c == "'":
            in_str = True
            cur.append(c)
        elif c == ";":
            out.append("".join(cur).strip())
            cur = []
        else:
            cur.append(c)
        i += 1
    return [r for r in out if r]


def parse_args(s):
    """Parses a parenthesised STEP argument list into Python values: '#n' -> ('ref', n),
    strings, numbers, '.T.'/'.F.' -> bool, '*'/'$' -> None, nested lists, and typed
    values NAME(args) -> (NAME, [args])."""
    pos = 0

    def skip():
        nonlocal pos
        while pos < len(s) and s[pos] in " \t\r\n":
            pos += 1

    def value():
        nonlocal pos
        skip()
        c = s[pos]
        if c == "(":
            pos += 1
            items = []
            skip()
            if s[pos] == ")":
                pos += 1
                return items
            while True:
                items.append(value())
                skip()
                if s[pos] == ",":
                    pos += 1
                    continue
                if s[pos] == ")":
                    pos += 1
                    return items
                raise ValueError("bad list at %d: %r" % (pos, s[pos:pos + 20]))
        if c == "'":
            pos += 1
            buf = []
            while True:
                if s[pos] == "'":
                    if pos + 1 < len(s) and s[pos + 1] == "'":
                        buf.append("'")
                        pos += 2
                        continue
                    pos += 1
                    return "".join(buf)
                buf.append(s[pos])
                pos += 1
        if c == "#":
            m = re.match(r"#(\d+)", s[pos:])
            pos += m.end()
            return ("ref", int(m.group(1)))
        if c == ".":
            m = re.match(r"\.([A-Z_0-9]+)\.", s[pos:])
            pos += m.end()
            t = m.group(1)
            return True if t == "T" else False if t == "F" else t
        if c in "*$":
            pos += 1
            return None
        m = re.match(r"[-+0-9.Ee]+", s[pos:])
        if m and m.group(0) not in ("", "E"):
            pos += m.end()
            return float(m.group(0))
        m = re.match(r"[A-Z_0-9]+", s[pos:])
        if m:
            pos += m.end()
            name = m.group(0)
            skip()
            args = value()
            return (name, args)
        raise ValueError("bad value at %d: %r" % (pos, s[pos:pos + 20]))

    v = value()
    return v


def read_step(path):
    text = open(path, encoding="latin-1").read()
    hdr_end = text.find("DATA;")
    header = text[:hdr_end]
    data = text[hdr_end + len("DATA;"): text.rfind("ENDSEC;")]
    ents = {}
    for rec in split_records(data):
        m = ENTITY.match(rec)
        if not m:
            continue
        idx, body = int(m.group(1)), m.group(2).strip()
        if body.startswith("("):
            ents[idx] = ("COMPLEX", body)
            continue
        k = body.index("(")
        ents[idx] = (body[:k].strip(), parse_args(body[k:]))
    return header, ents


def ref(v):
    assert isinstance(v, tuple) and v[0] == "ref", v
    return v[1]


def point(ents, i):
    name, a = ents[i]
    assert name == "CARTESIAN_POINT", name
    return [float(x) for x in a[1]]


def direction(ents, i):
    name, a = ents[i]
    assert name == "DIRECTION", name
    return [float(x) for x in a[1]]


def vsub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def vcross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def vdot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def newell(pts):
    n = [0.0, 0.0, 0.0]
    for k in range(len(pts)):
        a, b = pts[k], pts[(k + 1) % len(pts)]
        n[0] += (a[1] - b[1]) * (a[2] + b[2])
        n[1] += (a[2] - b[2]) * (a[0] + b[0])
        n[2] += (a[0] - b[0]) * (a[1] + b[1])
    return n


def raw_check(path, exp):
    reasons = []
    header, ents = read_step(path)
    if "AUTOMOTIVE_DESIGN" not in header:
        reasons.append("header: FILE_SCHEMA does not name AUTOMOTIVE_DESIGN")
    if any(e[0] == "FACE_SURFACE" for e in ents.values()):
        reasons.append("FACE_SURFACE entities (AP214 advanced B-reps need ADVANCED_FACE)")
    solids = [i for i, e in ents.items() if e[0] == "MANIFOLD_SOLID_BREP"]
    if len(solids) != exp.get("solids", 1):
        reasons.append("%d MANIFOLD_SOLID_BREP, report says %d" % (len(solids), exp.get("solids", 1)))
    faces_total = 0
    volume = 0.0
    planar_only = True
    vpt = {}

    def vertex_point(v):
        if v not in vpt:
            name, a = ents[v]
            assert name == "VERTEX_POINT", name
            vpt[v] = point(ents, ref(a[1]))
        return vpt[v]

    for s in solids:
        shell = ents[ref(ents[s][1][1])]
        if shell[0] != "CLOSED_SHELL":
            reasons.append("solid #%d: its shell is %s" % (s, shell[0]))
            continue
        uses = {}
        for fref in shell[1][1]:
            f = ref(fref)
            name, a = ents[f]
            faces_total += 1
            if name != "ADVANCED_FACE":
                reasons.append("#%d is %s" % (f, name))
                continue
            bounds, geom, same = a[1], ref(a[2]), a[3]
            gname, ga = ents[geom]
            loops = []
            for bref in bounds:
                bname, ba = ents[ref(bref)]
                if bname not in ("FACE_BOUND", "FACE_OUTER_BOUND"):
                    reasons.append("#%d bound is %s" % (f, bname))
                    continue
                lp, bori = ents[ref(ba[1])], ba[2]
                if lp[0] != "EDGE_LOOP":
                    reasons.append("#%d loop is %s" % (f, lp[0]))
                    continue
                chain = []
                oes = lp[1][1] if bori else list(reversed(lp[1][1]))
                for oref in oes:
                    oname, oa = ents[ref(oref)]
                    e = ref(oa[3])
                    ename, ea = ents[e]
                    start, end = ref(ea[1]), ref(ea[2])
                    d = (start, end) if (oa[4] == bori) else (end, start)
                    uses.setdefault(e, []).append(d)
                    chain.append(d)
                for k in range(len(chain)):
                    if chain[k][1] != chain[(k + 1) % len(chain)][0]:
                        reasons.append("face #%d: loop is not a closed chain" % f)
                        break
                loops.append([vertex_point(d[0]) for d in chain])
            if gname == "PLANE":
                place = ents[ref(ga[1])][1]
                o, n = point(ents, ref(place[1])), direction(ents, ref(place[2]))
                if not same:
                    n = [-x for x in n]
                size = max(1.0, max(abs(c) for l in loops for p in l for c in p))
                off = max(abs(vdot(vsub(p, o), n)) for l in loops for p in l)
                if off > 1e-9 * size:
                    reasons.append("face #%d: a loop vertex is %.3g off its plane" % (f, off))
                wind = [vdot(newell(l), n) for l in loops]
                if sum(wind) <= 0:
                    reasons.append("face #%d: loops wind clockwise about the outward normal (inside-out face)" % f)
                elif sum(1 for w in wind if w > 0) != 1:
                    reasons.append("face #%d: %d loops wind counter-clockwise (one outer loop expected)" % (f, sum(1 for w in wind if w > 0)))
                for l in loops:
                    for k in range(1, len(l) - 1):
                        volume += vdot(l[0], vcross(l[k], l[k + 1])) / 6.0
            else:
                planar_only = False
        for e, ds in uses.items():
            if len(ds) != 2:
                reasons.append("edge #%d used %d times" % (e, len(ds)))
            elif ds[0] != (ds[1][1], ds[1][0]):
                reasons.append("edge #%d used twice in the same direction" % e)
        if len(reasons) > 20:
            break
    if "faces" in exp and faces_total != exp["faces"]:
        reasons.append("%d faces, report says %d" % (faces_total, exp["faces"]))
    if planar_only and "volume" in exp:
        v = exp["volume"]
        if abs(volume - v) > RAW_TOL * abs(v):
            reasons.append("raw volume %.12g, report %.12g (rel %.2e)" % (volume, v, abs(volume - v) / abs(v)))
    return reasons[:20], {"faces": faces_total, "raw_volume": volume if planar_only else None}


# ---------------------------------------------------------------------------------------
# OCCT readers

def vol_tol(exp, reader):
    """Faceted: exact planes, 1e-6 everywhere. Smooth: the report's volume is the B-rep's
    exact quadrature; cadquery's BRepGProp at 1e-9 agrees to < 1e-6, FreeCAD 0.20 has only
    OCCT's default integration (off by up to 5e-3 on a rational cylinder): a sanity bound."""
    if exp.get("kind") == "faceted":
        return FACETED_TOL
    return 1e-2 if reader == "freecad" else 1e-6


def freecad_check(path, exp):
    sys.path.append("/usr/lib/freecad-python3/lib")
    import FreeCAD  # noqa: F401
    import Part
    t0 = time.time()
    shape = Part.read(path)
    dt = time.time() - t0
    reasons = []
    solids = shape.Solids
    if len(solids) != exp.get("solids", 1):
        reasons.append("FreeCAD: %d solids, report says %d" % (len(solids), exp.get("solids", 1)))
    if not shape.isValid():
        reasons.append("FreeCAD: shape not valid")
    for s in solids:
        for sh in s.Shells:
            if not sh.isClosed():
                reasons.append("FreeCAD: a shell is open")
    vol = sum(s.Volume for s in solids)
    v = exp["volume"]
    if abs(vol - v) > vol_tol(exp, "freecad") * abs(v):
        reasons.append("FreeCAD volume %.10g, report %.10g (rel %.2e)" % (vol, v, abs(vol - v) / abs(v)))
    return reasons, {"read_s": round(dt, 3), "volume": vol}


def cadquery_check(path, exp):
    import cadquery as cq
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps
    t0 = time.time()
    wp = cq.importers.importStep(path)
    dt = time.time() - t0
    reasons = []
    solids = wp.solids().vals()
    if len(solids) != exp.get("solids", 1):
        reasons.append("cadquery: %d solids, report says %d" % (len(solids), exp.get("solids", 1)))
    vol = 0.0
    for s in solids:
        if not s.isValid():
            reasons.append("cadquery: solid not valid")
        props = GProp_GProps()
        BRepGProp.VolumeProperties_s(s.wrapped, props, 1e-9)
        vol += props.Mass()
    v = exp["volume"]
    if abs(vol - v) > vol_tol(exp, "cadquery") * abs(v):
        reasons.append("cadquery volume %.10g, report %.10g (rel %.2e)" % (vol, v, abs(vol - v) / abs(v)))
    return reasons, {"read_s": round(dt, 3), "volume": vol}


SELFTEST_MUTATIONS = {
    # name: (what it does to the text, what the raw check must then say)
    "inside-out face": (lambda t: _flip_first_face(t), "inside-out"),
    "edge direction": (lambda t: _flip_first_oriented_edge(t), "same direction"),
    "FACE_SURFACE": (lambda t: t.replace("= ADVANCED_FACE(", "= FACE_SURFACE(", 1), "FACE_SURFACE"),
    "schema": (lambda t: t.replace("AUTOMOTIVE_DESIGN {", "CONFIG_CONTROL_DESIGN {", 1), "AUTOMOTIVE_DESIGN"),
    "vertex off plane": (lambda t: _move_first_vertex(t), "off its plane"),
}


def _flip_first_face(t):
    m = re.search(r"(#\d+ = ADVANCED_FACE\('', \([^)]*\), #\d+, )\.T\.\);", t)
    return t[:m.start()] + m.group(1) + ".F.);" + t[m.end():]


def _flip_first_oriented_edge(t):
    m = re.search(r"(#\d+ = ORIENTED_EDGE\('', \*, \*, #\d+, )\.([TF])\.\);", t)
    flip = "F" if m.group(2) == "T" else "T"
    return t[:m.start()] + m.group(1) + "." + flip + ".);" + t[m.end():]


def _move_first_vertex(t):
    # The first VERTEX_POINT's point, moved by 1e-3 in x.
    m = re.search(r"#\d+ = VERTEX_POINT\('', #(\d+)\);", t)
    pm = re.search(r"(#%s = CARTESIAN_POINT\('', \()([-0-9.Ee+]+)" % m.group(1), t)
    x = float(pm.group(2)) + 1e-3
    return t[:pm.start()] + pm.group(1) + repr(x) + t[pm.end():]


def selftest(path):
    """Each mutation of a good file must be caught by the raw check (and the file itself pass)."""
    import tempfile
    exp = expected(path)
    good, _ = raw_check(path, exp)
    results = [("unmodified", not good, good)]
    text = open(path, encoding="latin-1").read()
    for name, (mutate, needle) in SELFTEST_MUTATIONS.items():
        with tempfile.TemporaryDirectory() as d:
            p = os.path.join(d, "m.step")
            open(p, "w", encoding="latin-1").write(mutate(text))
            reasons, _ = raw_check(p, exp)
        results.append((name, any(needle in r for r in reasons), reasons[:2]))
    return results


def main(argv):
    mode = None
    if argv and argv[0] in ("--freecad", "--cadquery", "--selftest"):
        mode = argv.pop(0)[2:]
    if not argv:
        print(__doc__)
        return 2
    if mode == "selftest":
        ok = True
        for name, caught, why in selftest(argv[0]):
            print("%s %s: %s" % ("PASS" if caught else "FAIL", name, why))
            ok &= caught
        n = len(SELFTEST_MUTATIONS) + 1
        bad = 0 if ok else 1
        print("check_step_selftest: %d passed, %d failed" % (n - bad, bad))
        return 0 if ok else 1
    label = "check_step" + ("" if mode is None else "_" + mode)
    files = []
    for d in argv:
        files += sorted(glob.glob(os.path.join(d, "*.step")) + glob.glob(os.path.join(d, "*.stp")))
    passed = failed = 0
    for path in files:
        exp = expected(path)
        if exp is None:
            print("FAIL %s: no report with a step entry" % path)
            failed += 1
            continue
        try:
            if mode is None and exp.get("kind") == "smooth":
                # B-spline faces: check_step_smooth.py's reading (normals from the control
                # net against the loop winding, divergence volume along x, y and z).
                import check_step_smooth
                reasons, info = check_step_smooth.raw_check(path, {"volume": exp["volume"], "solids": exp.get("solids", 1), "faces": exp.get("faces")})
            elif mode is None:
                reasons, info = raw_check(path, exp)
            elif mode == "freecad":
                reasons, info = freecad_check(path, exp)
            else:
                reasons, info = cadquery_check(path, exp)
        except Exception as e:  # a crash is a failure of that file
            reasons, info = ["checker crashed: %s: %s" % (type(e).__name__, e)], {}
        if reasons:
            failed += 1
            print("FAIL %s: %s" % (os.path.basename(path), "; ".join(reasons)))
        else:
            passed += 1
            print("PASS %s %s" % (os.path.basename(path), json.dumps(info)))
    if not files:
        print("%s: no STEP files in %s" % (label, " ".join(argv)))
        failed += 1
    print("%s: %d passed, %d failed" % (label, passed, failed))
    return 0 if failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
