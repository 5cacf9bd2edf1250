"""Pure-Python (stdlib only) mesh readers/writers and geometry helpers.

Runs under the verify venv *and* under Debian's /usr/bin/python3 (FreeCAD),
so it must not import numpy or anything outside the standard library.

Every reader returns ``(vertices, faces)``:
  vertices: list of (x, y, z) float tuples (Python floats = doubles)
  faces:    list of lists of int (0-based), polygons kept as polygons

Conventions shared with the Rust side:
  * polygons are triangulated as a fan from their vertex 0
    (``fan_triangulate``), which is also what the volume uses;
  * STL vertices are welded when their float32 coordinates are equal
    (bit-identical apart from +0.0 == -0.0).
"""

import math
import struct

__all__ = [
    "read_mesh", "read_stl", "read_obj", "read_ply", "read_off",
    "fan_triangulate", "signed_volume", "area", "polygon_area",
    "write_obj", "write_off", "write_stl", "write_ply", "MeshFormatError",
    "mesh_kind",
]


class MeshFormatError(ValueError):
    pass


def mesh_kind(path):
    """'stl' | 'obj' | 'ply' | 'off' | None, from the file name."""
    low = path.lower()
    for ext in ("stl", "obj", "ply", "off"):
        if low.endswith("." + ext):
            return ext
    return None


def holds_triangles(path, report):
    """STL, or an OBJ/PLY/OFF written with triangle faces (the default, `output_faces`)."""
    return mesh_kind(path) == "stl" or (isinstance(report, dict) and report.get("output_faces") == "triangles")


def report_for_file(path, report):
    """The report figures that describe this file. STL holds the triangulated mesh, in which
    hexagons fan around their centre samples: its volume and area are the report's
    `triangulated_volume` / `triangulated_area` (equal to `volume` / `area` for other kinds)."""
    if isinstance(report, dict) and holds_triangles(path, report):
        report = dict(report)
        for key in ("volume", "area"):
            if isinstance(report.get("triangulated_" + key), (int, float)):
                report[key] = report["triangulated_" + key]
    return report


def read_mesh(path):
    kind = mesh_kind(path)
    if kind is None:
        raise MeshFormatError("unknown mesh extension: %s" % path)
    return {"stl": read_stl, "obj": read_obj, "ply": read_ply, "off": read_off}[kind](path)


# ---------------------------------------------------------------- STL

def _stl_is_binary(data):
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if 84 + 50 * n == len(data):
            return True
    head = data[:512].lstrip()
    if head[:5].lower() == b"solid":
        return False
    if len(data) < 84:
        raise MeshFormatError("STL too short")
    raise MeshFormatError("binary STL size does not match its triangle count")


def read_stl(path):
    with open(path, "rb") as fh:
        data = fh.read()
    index = {}
    verts = []
    faces = []

    def vid(key):
        i = index.get(key)
        if i is None:
            i = len(verts)
            index[key] = i
            verts.append(key)
        return i

    if _stl_is_binary(data):
        (n,) = struct.unpack_from("<I", data, 80)
        unpack = struct.Struct("<12fH").unpack_from
        for t in range(n):
            r = unpack(data, 84 + 50 * t)
            faces.append([vid((r[3], r[4], r[5])), vid((r[6], r[7], r[8])),
                          vid((r[9], r[10], r[11]))])
    else:
        f32 = struct.Struct("<f")
        def to32(tok):
            return f32.unpack(f32.pack(float(tok)))[0]
        cur = None
        for lineno, line in enumerate(data.decode("ascii", "replace").splitlines(), 1):
            tok = line.split()
            if not tok:
                continue
            key = tok[0].lower()
            if key == "outer":
                cur = []
            elif key == "vertex":
                if cur is None or len(tok) != 4:
                    raise MeshFormatError("%s:%d: bad vertex line" % (path, lineno))
                cur.append(vid((to32(tok[1]), to32(tok[2]), to32(tok[3]))))
            elif key == "endloop":
                if cur is None or len(cur) != 3:
                    raise MeshFormatError("%s:%d: facet without 3 vertices" % (path, lineno))
                faces.append(cur)
                cur = None
    return verts, faces


# ---------------------------------------------------------------- OBJ

def read_obj(path):
    verts = []
    faces = []
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        pending = ""
        for lineno, line in enumerate(fh, 1):
            line = line.split("#", 1)[0].rstrip()
            if line.endswith("\\"):
                pending += line[:-1] + " "
                continue
            line = pending + line
            pending = ""
            tok = line.split()
            if not tok:
                continue
            if tok[0] == "v":
                if len(tok) < 4:
                    raise MeshFormatError("%s:%d: short v line" % (path, lineno))
                verts.append((float(tok[1]), float(tok[2]), float(tok[3])))
            elif tok[0] == "f":
                nv = len(verts)
                face = []
                for t in tok[1:]:
                    s = t.split("/", 1)[0]
                    i = int(s)
                    if i > 0:
                        face.append(i - 1)
                    elif i < 0:
                        face.append(nv + i)
                    else:
                        raise MeshFormatError("%s:%d: index 0" % (path, lineno))
                faces.append(face)
    return verts, faces


# ---------------------------------------------------------------- PLY

_PLY_TYPES = {
    "char": "b", "int8": "b", "uchar": "B", "uint8": "B",
    "short": "h", "int16": "h", "ushort": "H", "uint16": "H",
    "int": "i", "int32": "i", "uint": "I", "uint32": "I",
    "float": "f", "float32": "f", "double": "d", "float64": "d",
}


def _ply_type(name, path):
    try:
        return _PLY_TYPES[name]
    except KeyError:
        raise MeshFormatError("%s: unknown PLY type %r" % (path, name))


def read_ply(path):
    with open(path, "rb") as fh:
        data = fh.read()
    if not data.startswith(b"ply"):
        raise MeshFormatError("%s: not a PLY file" % path)
    end = data.find(b"end_header")
    if end < 0:
        raise MeshFormatError("%s: no end_header" % path)
    nl = data.find(b"\n", end)
    body_start = len(data) if nl < 0 else nl + 1
    header = data[:end].decode("ascii", "replace").splitlines()
    fmt = None
    elements = []  # [name, count, [(pname, type | ('list', ctype, itype))]]
    for line in header[1:]:
        tok = line.split()
        if not tok or tok[0] in ("comment", "obj_info"):
            continue
        if tok[0] == "format":
            fmt = tok[1]
        elif tok[0] == "element":
            elements.append([tok[1], int(tok[2]), []])
        elif tok[0] == "property":
            if not elements:
                raise MeshFormatError("%s: property before element" % path)
            if tok[1] == "list":
                elements[-1][2].append((tok[4], ("list", _ply_type(tok[2], path),
                                                 _ply_type(tok[3], path))))
            else:
                elements[-1][2].append((tok[2], _ply_type(tok[1], path)))
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise MeshFormatError("%s: unsupported PLY format %r" % (path, fmt))

    verts = []
    faces = []
    if fmt == "ascii":
        toks = data[body_start:].split()
        pos = 0
        for name, count, props in elements:
            if name == "vertex":
                names = [p[0] for p in props]
                for axis in ("x", "y", "z"):
                    if axis not in names:
                        raise MeshFormatError("%s: vertex has no %s" % (path, axis))
            for _ in range(count):
                rec = {}
                for pname, ptype in props:
                    if isinstance(ptype, tuple):
                        n = int(toks[pos])
                        rec[pname] = [int(t) for t in toks[pos + 1:pos + 1 + n]]
                        pos += 1 + n
                    else:
                        rec[pname] = toks[pos]
                        pos += 1
                if name == "vertex":
                    verts.append((float(rec["x"]), float(rec["y"]), float(rec["z"])))
                elif name == "face":
                    faces.append(_ply_face_indices(rec, path))
            if pos > len(toks):
                raise MeshFormatError("%s: truncated PLY body" % path)
        return verts, faces

    bo = "<" if fmt == "binary_little_endian" else ">"
    pos = body_start
    try:
        for name, count, props in elements:
            if all(not isinstance(t, tuple) for _, t in props):
                # fixed-size records: one struct for the whole element
                rec = struct.Struct(bo + "".join(t for _, t in props))
                if name == "vertex":
                    names = [p for p, _ in props]
                    try:
                        ix, iy, iz = names.index("x"), names.index("y"), names.index("z")
                    except ValueError:
                        raise MeshFormatError("%s: vertex lacks x/y/z" % path)
                    chunk = data[pos:pos + rec.size * count]
                    if len(chunk) != rec.size * count:
                        raise MeshFormatError("%s: truncated vertex data" % path)
                    verts = [(float(r[ix]), float(r[iy]), float(r[iz]))
                             for r in rec.iter_unpack(chunk)]
                elif name == "face":
                    raise MeshFormatError("%s: face element without index list" % path)
                pos += rec.size * count
                continue
            # variable-size records (lists)
            plan = []
            for pname, ptype in props:
                if isinstance(ptype, tuple):
                    plan.append((pname, True, struct.Struct(bo + ptype[1]), ptype[2]))
                else:
                    plan.append((pname, False, struct.Struct(bo + ptype), None))
            simple_face = (name == "face" and len(plan) == 1 and plan[0][1]
                           and plan[0][0] in ("vertex_indices", "vertex_index"))
            cache = {}
            for _ in range(count):
                if simple_face:
                    cs, it = plan[0][2], plan[0][3]
                    (n,) = cs.unpack_from(data, pos)
                    pos += cs.size
                    st = cache.get(n)
                    if st is None:
                        st = cache[n] = struct.Struct(bo + it * n)
                    faces.append(list(st.unpack_from(data, pos)))
                    pos += st.size
                    continue
                rec = {}
                for pname, islist, cs, it in plan:
                    if islist:
                        (n,) = cs.unpack_from(data, pos)
                        pos += cs.size
                        st = struct.Struct(bo + it * n)
                        rec[pname] = list(st.unpack_from(data, pos))
                        pos += st.size
                    else:
                        rec[pname] = cs.unpack_from(data, pos)[0]
                        pos += cs.size
                if name == "vertex":
                    verts.append((float(rec["x"]), float(rec["y"]), float(rec["z"])))
                elif name == "face":
                    faces.append(_ply_face_indices(rec, path))
    except struct.error:
        raise MeshFormatError("%s: truncated PLY body" % path)
    if pos != len(data):
        raise MeshFormatError("%s: %d trailing bytes after PLY body" % (path, len(data) - pos))
    return verts, faces


def _ply_face_indices(rec, path):
    for key in ("vertex_indices", "vertex_index"):
        if key in rec:
            return [int(i) for i in rec[key]]
    raise MeshFormatError("%s: face without vertex_indices" % path)


# ---------------------------------------------------------------- OFF

def read_off(path):
    with open(path, "r", encoding="utf-8", errors="replace") as fh:
        text = fh.read()
    lines = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            lines.append(line)
    if not lines:
        raise MeshFormatError("%s: empty OFF" % path)
    first = lines[0].split()
    magic = first[0]
    core = magic[2:] if magic.startswith("ST") else magic
    core = core.lstrip("CN")
    if core != "OFF" or magic.startswith("4") or "n" in magic:
        raise MeshFormatError("%s: unsupported OFF header %r" % (path, magic))
    rest = first[1:]
    li = 1
    if not rest:
        rest = lines[1].split()
        li = 2
    nv, nf = int(rest[0]), int(rest[1])
    verts = []
    for k in range(nv):
        t = lines[li + k].split()
        verts.append((float(t[0]), float(t[1]), float(t[2])))
    li += nv
    faces = []
    for k in range(nf):
        t = lines[li + k].split()
        n = int(t[0])
        if len(t) < n + 1:
            raise MeshFormatError("%s: short face line" % path)
        faces.append([int(x) for x in t[1:n + 1]])  # trailing colour ignored
    return verts, faces


# ---------------------------------------------------------------- geometry

def fan_triangulate(faces):
    """Fan from each polygon's vertex 0: [a,b,c,d] -> [a,b,c],[a,c,d]."""
    tris = []
    for f in faces:
        a = f[0]
        for i in range(1, len(f) - 1):
            tris.append((a, f[i], f[i + 1]))
    return tris


def signed_volume(verts, faces):
    """Divergence theorem over the fan triangulation, in double (fsum)."""
    terms = []
    for f in faces:
        ax, ay, az = verts[f[0]]
        for i in range(1, len(f) - 1):
            bx, by, bz = verts[f[i]]
            cx, cy, cz = verts[f[i + 1]]
            terms.append(ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz)
                         + az * (bx * cy - by * cx))
    return math.fsum(terms) / 6.0


def _fan_crosses(verts, face):
    """Cross products (b - a) x (c - a) of the fan triangles (a, b, c) from vertex 0."""
    ax, ay, az = verts[face[0]]
    for i in range(1, len(face) - 1):
        bx, by, bz = verts[face[i]]
        cx, cy, cz = verts[face[i + 1]]
        ux, uy, uz = bx - ax, by - ay, bz - az
        vx, vy, vz = cx - ax, cy - ay, cz - az
        yield uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx


def polygon_area(verts, face):
    """|vector area| of a polygon (exact for planar polygons, convex or not)."""
    sx = sy = sz = 0.0
    for x, y, z in _fan_crosses(verts, face):
        sx, sy, sz = sx + x, sy + y, sz + z
    return 0.5 * math.sqrt(sx * sx + sy * sy + sz * sz)


def fan_area(verts, face):
    """Sum of the unsigned areas of the fan triangles from vertex 0."""
    return sum(0.5 * math.sqrt(x * x + y * y + z * z) for x, y, z in _fan_crosses(verts, face))


def area(verts, faces):
    """Surface area in orgmesh's convention: triangles and quads (possibly non-planar sheet
    faces) by their fan triangles from vertex 0 -- the triangles an STL export holds --, and
    polygons of 5 or more sides (planar caps and walls) by their vector area."""
    return math.fsum(fan_area(verts, f) if len(f) <= 4 else polygon_area(verts, f) for f in faces)


# ---------------------------------------------------------------- writers (for tests)

def _fmt(x):
    return repr(float(x))


def write_obj(path, verts, faces, negative=False, slashes=False):
    with open(path, "w") as fh:
        fh.write("# orgmesh verify test mesh\n")
        for v in verts:
            fh.write("v %s %s %s\n" % tuple(_fmt(c) for c in v))
        nv = len(verts)
        for f in faces:
            idx = [(i - nv) if negative else (i + 1) for i in f]
            fh.write("f " + " ".join(("%d/%d/%d" % (i, 1, 1)) if slashes else str(i)
                                     for i in idx) + "\n")


def write_off(path, verts, faces, color=False):
    with open(path, "w") as fh:
        fh.write("COFF\n" if color else "OFF\n")
        fh.write("# comment\n%d %d 0\n" % (len(verts), len(faces)))
        for v in verts:
            fh.write(" ".join(_fmt(c) for c in v) + (" 255 0 0 255" if color else "") + "\n")
        for f in faces:
            fh.write("%d %s\n" % (len(f), " ".join(str(i) for i in f)))


def write_stl(path, verts, faces, ascii=False, center_fan=True):
    """Triangles as a fan from vertex 0; with center_fan, polygons with > 4
    vertices are fanned from an added centroid (valid for star-shaped caps,
    where a vertex-0 fan of a non-convex polygon would overlap itself)."""
    verts = list(verts)
    tris = []
    for f in faces:
        if center_fan and len(f) > 4:
            c = len(verts)
            verts.append(tuple(math.fsum(verts[i][k] for i in f) / len(f) for k in range(3)))
            tris.extend((c, f[i], f[(i + 1) % len(f)]) for i in range(len(f)))
        else:
            tris.extend(fan_triangulate([f]))
    if ascii:
        with open(path, "w") as fh:
            fh.write("solid test\n")
            for t in tris:
                fh.write("facet normal 0 0 0\n outer loop\n")
                for i in t:
                    fh.write("  vertex %s %s %s\n" % tuple(repr(c) for c in
                                                          struct.unpack("<3f", struct.pack("<3f", *verts[i]))))
                fh.write(" endloop\nendfacet\n")
            fh.write("endsolid test\n")
    else:
        with open(path, "wb") as fh:
            fh.write(b"solid binary header that starts with solid".ljust(80, b" "))
            fh.write(struct.pack("<I", len(tris)))
            for t in tris:
                fh.write(struct.pack("<12fH", 0, 0, 0, *verts[t[0]], *verts[t[1]], *verts[t[2]], 0))


def write_ply(path, verts, faces, fmt="binary_little_endian", vtype="double",
              itype="int", ctype=None, color=False, extra=False):
    """ctype None: uchar list counts unless a face has > 255 vertices, then uint."""
    if ctype is None:
        ctype = "uint" if any(len(f) > 255 for f in faces) else "uchar"
    bo = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(fmt)
    head = ["ply", "format %s 1.0" % fmt, "comment test", "element vertex %d" % len(verts),
            "property %s x" % vtype, "property %s y" % vtype, "property %s z" % vtype]
    if extra:
        head.append("property float confidence")
    if color:
        head += ["property uchar red", "property uchar green", "property uchar blue"]
    head += ["element face %d" % len(faces),
             "property list %s %s vertex_indices" % (ctype, itype)]
    if extra:
        head.append("property uchar flags")
    head.append("end_header")
    with open(path, "wb") as fh:
        fh.write(("\n".join(head) + "\n").encode())
        if bo is None:
            for v in verts:
                fh.write((" ".join(_fmt(c) for c in v) + (" 0.5" if extra else "")
                          + (" 1 2 3" if color else "") + "\n").encode())
            for f in faces:
                fh.write(("%d %s%s\n" % (len(f), " ".join(str(i) for i in f),
                                         " 7" if extra else "")).encode())
            return
        vt = _PLY_TYPES[vtype]
        for v in verts:
            fh.write(struct.pack(bo + vt * 3, *v))
            if extra:
                fh.write(struct.pack(bo + "f", 0.5))
            if color:
                fh.write(struct.pack("BBB", 1, 2, 3))
        ct, it = _PLY_TYPES[ctype], _PLY_TYPES[itype]
        for f in faces:
            fh.write(struct.pack(bo + ct + it * len(f), len(f), *f))
            if extra:
                fh.write(struct.pack("B", 7))
