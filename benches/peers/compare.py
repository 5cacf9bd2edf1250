"""benches/peers/compare.py: the driver of benches/compare (which installs what is needed, builds the
PCL harness and calls this with the binaries' paths). It generates the data (surface.py), runs every
tool as a whole process on the same data, measures wall time and peak RSS the same way for all
(wall time by time.perf_counter around fork → reap; peak RSS by GNU time's %M, i.e. wait4's
ru_maxrss of the command and its waited-for descendants), checks and compares the outputs (metrics.py), judges the
acceptance lines of orgmesh issue 8 and writes the Markdown report (docs/BENCHMARKS.md by default).

Every row it tries is counted: a row that ran and whose output could be checked passes, a row that
errored or whose output failed its check fails, a row not run says `skipped: WHY`. The acceptance
lines are figures (PASS/FAIL in the report), not harness failures, unless --strict.
"""
import argparse
import datetime
import json
import math
import os
import platform
import re
import shlex
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import metrics
import surface

HERE = os.path.dirname(os.path.abspath(__file__))
MIB = 1 << 20
GIB = 1 << 30

# The acceptance bounds of orgmesh issue 8 ("Performance and scale"), each stated where it is judged.
FLOOR_RATIO_MAX = 2.0        # orgmesh NPY → file, whole process, ≤ 2 × a plain buffered write of its bytes
OBJECT_RSS_MAX = 1e9         # peak RSS ≤ 1 GB (read as 10⁹ bytes, the stricter reading)
STREAM_LINEARITY_MAX = 1.20  # ns per sample: max/min ≤ 1.20 across the streaming sizes (±20 %)
STREAM_RSS_SPREAD_MAX = 1.10  # peak RSS: max/min ≤ 1.10 across the streaming sizes (10 %)
PCL_RATIO_MIN = 3.0          # PCL OrganizedFastMesh time / orgmesh time (both binary STL) ≥ 3
POISSON_RATIO_MIN = 50.0     # Open3D Poisson depth 10 time / orgmesh time (both binary PLY) ≥ 50
ACCEPT_SIZE = (2000, 3000)   # the issue's 6 M-sample object scan
ACCEPT_STREAM = [(2000, 3000), (6000, 10000), (18000, 33333)]


def log(msg):
    print(msg, flush=True)


def parse_size(s):
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", s)
    if not m:
        raise argparse.ArgumentTypeError(f"size {s!r}: expected ROWSxCOLS, e.g. 2000x3000")
    r, c = int(m.group(1)), int(m.group(2))
    if r < 2 or c < 3:
        raise argparse.ArgumentTypeError(f"size {s!r}: at least 2 rows and 3 columns")
    return r, c


def parse_sizes(s):
    return [parse_size(x) for x in s.split(",") if x.strip()]


def fmt_size(rc):
    return f"{rc[0]}×{rc[1]}"


def fmt_samples(n):
    return f"{n / 1e6:g} M" if n >= 1e6 else f"{n / 1e3:g} k"


def mem_available():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    return 0


def mem_total():
    with open("/proc/meminfo") as f:
        for line in f:
            if line.startswith("MemTotal:"):
                return int(line.split()[1]) * 1024
    return 0


class Run:
    """One measured child process."""

    def __init__(self, cmd, rc, wall_s, maxrss, stdout, stderr, killed):
        self.cmd, self.rc, self.wall_s, self.maxrss, self.stdout, self.stderr, self.killed = cmd, rc, wall_s, maxrss, stdout, stderr, killed

    @property
    def ok(self):
        return self.rc == 0 and self.killed is None

    def why(self):
        if self.killed == "timeout":
            return f"killed at the time cap ({self.wall_s:.0f} s)"
        if self.killed == "memory":
            return "killed by the memory watchdog (MemAvailable fell below the floor)"
        tail = self.stderr.strip().splitlines()[-3:]
        return f"exit {self.rc}: " + " | ".join(tail)


TIME = "/usr/bin/time"


def measure(cmd, stdout_path=None, timeout=None, min_available=2 * GIB, keep_stdout=True):
    """Run cmd as a whole process (own session, stdin /dev/null); stdout to stdout_path ('-null' for
    /dev/null, None: captured). Wall time: perf_counter from before the fork to after the reap.
    Peak RSS: GNU time's %M, the ru_maxrss that wait4 gives for the command (and the children it
    waited for). GNU time forks the command from its own small image: a command forked straight
    from this Python process would inherit this process's RSS as its high-water mark (Linux keeps
    the larger of the pre-exec and post-exec marks). A watchdog kills the process group at the time
    cap or when the machine's MemAvailable falls below min_available (the machine is shared)."""
    if stdout_path == "-null":
        out_f = open(os.devnull, "wb")
    elif stdout_path is not None:
        out_f = open(stdout_path, "wb")
    else:
        out_f = tempfile.TemporaryFile()
    err_f = tempfile.TemporaryFile()
    tf = tempfile.NamedTemporaryFile(prefix="compare-time.", delete=False)
    tf.close()
    killed = []
    stop = threading.Event()
    os.sync()  # untimed: no run pays for the writeback of the previous run's output
    t0 = time.perf_counter()
    p = subprocess.Popen([TIME, "-o", tf.name, "-f", "rss_kib %M"] + list(cmd), stdin=subprocess.DEVNULL, stdout=out_f, stderr=err_f,
                         start_new_session=True)

    def watch():
        while not stop.wait(0.2):
            why = None
            if timeout is not None and time.perf_counter() - t0 > timeout:
                why = "timeout"
            elif mem_available() < min_available:
                why = "memory"
            if why:
                killed.append(why)
                try:
                    os.killpg(p.pid, 9)
                except ProcessLookupError:
                    pass
                return

    th = threading.Thread(target=watch, daemon=True)
    th.start()
    p.wait()
    wall = time.perf_counter() - t0
    stop.set()
    th.join()
    with open(tf.name) as f:
        tout = f.read()
    os.remove(tf.name)
    m = re.findall(r"^rss_kib (\d+)$", tout, re.M)
    maxrss = int(m[-1]) * 1024 if m else 0
    stdout = ""
    if stdout_path is None and keep_stdout:
        out_f.seek(0)
        stdout = out_f.read().decode("utf-8", "replace")
    out_f.close()
    err_f.seek(0)
    stderr = err_f.read().decode("utf-8", "replace")
    err_f.close()
    rc = p.returncode
    if not m and not killed:
        stderr += "\n" + tout  # e.g. "Command terminated by signal N"
    return Run(cmd, rc, wall, maxrss, stdout, stderr, killed[0] if killed else None)


def rm(path):
    try:
        os.remove(path)
    except FileNotFoundError:
        pass


def buffered_write(data, path, chunk=MIB):
    """The floor: write the bytes to a new file through a buffered writer in chunk-sized writes
    (the target removed first: overwriting a big file costs extra); seconds from open to close."""
    rm(path)
    mv = memoryview(data)
    os.sync()  # untimed, as before every measured process
    t0 = time.perf_counter()
    with open(path, "wb", buffering=chunk) as f:
        for off in range(0, len(mv), chunk):
            f.write(mv[off:off + chunk])
    return time.perf_counter() - t0


def median(xs):
    return statistics.median(xs) if xs else float("nan")


def flags_supported(help_text, flags):
    """The flags (tokens starting with --) of a flag list that the binary's help does not name."""
    missing = []
    for tok in flags:
        if tok.startswith("--"):
            name = tok.split("=", 1)[0]
            if not re.search(r"(^|[\s,])" + re.escape(name) + r"([\s=<,]|$)", help_text, re.M):
                missing.append(name)
    return missing


class Harness:
    def __init__(self, a):
        self.a = a
        self.rows = []          # every row tried, in order
        self.skips = []         # (what, why)
        self.passed = 0
        self.failed = 0
        self.notes = []
        self.work = os.path.abspath(a.work)
        self.data = os.path.join(self.work, "data")
        self.outd = os.path.join(self.work, "out")
        os.makedirs(self.data, exist_ok=True)
        os.makedirs(self.outd, exist_ok=True)
        self.bin = a.orgmesh
        self.flags = shlex.split(os.environ.get("ORGMESH_FLAGS", "--max-samples 1G --max-bytes 64G"))
        self.file_flags = shlex.split(os.environ.get("ORGMESH_FILE_FLAGS", ""))
        self.stream_flags = shlex.split(os.environ.get("ORGMESH_STREAM_FLAGS", "--stream"))
        self.check_flags = shlex.split(os.environ.get("ORGMESH_CHECK_FLAGS", "--max-bytes 64G --max-faces 1G --max-vertices 1G"))
        self.min_available = int(a.min_available_gib * GIB)
        self.n_mesh, self.n_truth = a.samples
        self.margin = a.margin
        self.t_start = time.time()
        self.load_start = os.getloadavg()

    # --- bookkeeping -------------------------------------------------------------------------

    def count(self, ok, what):
        if ok:
            self.passed += 1
            log(f"PASS {what}")
        else:
            self.failed += 1
            log(f"FAIL {what}")

    def skip(self, what, why):
        self.skips.append((what, why))
        log(f"skipped: {what}: {why}")

    # --- orgmesh's flags ---------------------------------------------------------------------

    def probe_orgmesh(self):
        r = subprocess.run([self.bin, "--version"], capture_output=True, text=True)
        self.orgmesh_version = (r.stdout or r.stderr).strip()
        self.help = subprocess.run([self.bin, "reconstruct", "--help"], capture_output=True, text=True).stdout
        self.flag_notes = {}
        for name in ("flags", "file_flags", "stream_flags"):
            fl = getattr(self, name)
            missing = flags_supported(self.help, fl)
            if missing:
                # drop each missing flag and, when it takes a value (next token not a flag), its value
                kept, drop = [], False
                for tok in fl:
                    if drop and not tok.startswith("--"):
                        drop = False
                        continue
                    drop = tok.startswith("--") and tok.split("=", 1)[0] in missing
                    if not drop:
                        kept.append(tok)
                setattr(self, name, kept)
                self.flag_notes[name] = missing
                log(f"note: {' '.join(missing)}: not supported by this binary ({self.bin}); run without")

    def stream_supported(self):
        return "stream_flags" not in self.flag_notes

    # --- data --------------------------------------------------------------------------------

    def cached(self, path, params, make):
        """Make path (and its companions) unless a manifest next to it records the same params."""
        man = path + ".params.json"
        if os.path.exists(path) and os.path.exists(man):
            with open(man) as f:
                if json.load(f) == params:
                    return False
        rm(man)
        make()
        with open(man, "w") as f:
            json.dump(params, f)
        return True

    def params(self, kind, size, **extra):
        return {"surface": "60+20sin(pi z/200)+5cos(5t)+0.3sin(37t+z/7) v1", "kind": kind, "size": list(size),
                "noise_sigma": self.a.noise, "seed": self.a.seed, **extra}

    def make_object_data(self, size):
        rows, cols = size
        tag = f"{rows}x{cols}"
        self.scan = os.path.join(self.data, f"scan-{tag}.npy")
        self.pcd = os.path.join(self.data, f"cloud-{tag}.pcd")
        self.ply = os.path.join(self.data, f"cloud-{tag}.ply")
        self.bpa_stride = self.a.bpa_stride
        self.ply_sub = os.path.join(self.data, f"cloud-{tag}-every{self.bpa_stride}.ply")
        t0 = time.perf_counter()
        n, s = self.a.noise, self.a.seed
        made = [self.cached(self.scan, self.params("scan-f64", size), lambda: surface.write_scan(self.scan, rows, cols, np.float64, n, s)),
                self.cached(self.pcd, self.params("pcd", size), lambda: surface.write_pcd(self.pcd, rows, cols, n, s))]
        if not self.a.skip_peers:
            made.append(self.cached(self.ply, self.params("ply", size), lambda: surface.write_ply_cloud(self.ply, rows, cols, n, s)))
            made.append(self.cached(self.ply_sub, self.params("ply", size, stride=self.bpa_stride),
                                    lambda: surface.write_ply_cloud(self.ply_sub, rows, cols, n, s, stride=self.bpa_stride)))
        log(f"data: {fmt_size(size)} object scan, {'made' if any(made) else 'cached'} in {time.perf_counter() - t0:.1f} s ({self.data})")

    # --- output checks -----------------------------------------------------------------------

    def check_output(self, row, path, expect_solid):
        """orgmesh check, trimesh's watertightness and the distances of one output file."""
        row["out_bytes"] = os.path.getsize(path)
        r = measure([self.bin, "check", path, "--json"] + self.check_flags, timeout=self.a.check_cap, min_available=self.min_available)
        try:
            rep = json.loads(r.stdout)
            row["check"] = {k: rep.get(k) for k in ("condition", "solid", "closed", "manifold", "oriented", "boundary_edges", "self_intersections", "faces", "vertices", "components")}
            row["check_s"] = r.wall_s
        except (json.JSONDecodeError, TypeError):
            row["check"] = {"condition": f"check failed ({r.why()})"}
        t0 = time.perf_counter()
        try:
            mesh = metrics.load(path)
            row["faces"] = int(len(mesh.faces))
            row["watertight"], row["winding"] = metrics.watertight(mesh)
            row["dist"] = metrics.distances(mesh, self.n_mesh, self.n_truth, self.margin, self.a.seed)
            del mesh
            readable = True
        except Exception as e:  # an unreadable output is that row's failure, reported, not the harness's
            row["analysis_error"] = f"{type(e).__name__}: {e}"
            readable = False
        row["analysis_s"] = time.perf_counter() - t0
        ok = readable
        what = f"{row['name']}: output {os.path.basename(path)} checked"
        if expect_solid:
            ok = ok and row["check"].get("solid") is True and row.get("watertight") is True
            what += " (solid by orgmesh check, watertight by trimesh)"
        self.count(ok, what)
        if not self.a.keep_data:
            rm(path)

    # --- rows --------------------------------------------------------------------------------

    def orgmesh_file_row(self, fmt):
        out = os.path.join(self.outd, f"orgmesh.{fmt}")
        floor_path = os.path.join(self.outd, f"floor.{fmt}")
        dd_path = os.path.join(self.outd, f"dd.{fmt}")
        cmd = [self.bin, "reconstruct", self.scan, "-o", out, "--json"] + self.flags + self.file_flags
        row = {"name": f"orgmesh NPY → binary {fmt.upper()}", "tool": "orgmesh", "fmt": fmt, "cmd": cmd, "runs": []}
        floors, dds, data = [], [], None
        for k in range(self.a.repeat):
            rm(out)
            r = measure(cmd, timeout=self.a.orgmesh_cap, min_available=self.min_available)
            row["runs"].append(r)
            if not r.ok:
                break
            if data is None:
                with open(out, "rb") as f:
                    data = f.read()  # untimed: the floor writes these very bytes
            floors.append(buffered_write(data, floor_path))
            rm(floor_path)
            d = measure(["dd", "if=/dev/zero", f"of={dd_path}", "bs=1M", f"count={math.ceil(len(data) / MIB)}", "status=none"], min_available=self.min_available)
            rm(dd_path)
            if d.ok:
                dds.append(d)
        self.rows.append(row)
        last = row["runs"][-1]
        if not last.ok:
            row["error"] = last.why()
            self.count(False, f"{row['name']}: {row['error']}")
            return row
        row["wall_s"] = median([r.wall_s for r in row["runs"]])
        row["rss"] = max(r.maxrss for r in row["runs"])
        try:
            rep = json.loads(last.stdout)
            row["condition"] = rep.get("condition")
            row["report_faces"] = rep.get("faces")
        except json.JSONDecodeError:
            row["condition"] = "no report"
        row["floor_s"] = median(floors)
        row["floor_all"] = floors
        row["dd_s"] = median([d.wall_s for d in dds]) if dds else None
        row["dd_rss"] = max((d.maxrss for d in dds), default=None)
        row["floor_bytes"] = len(data)
        del data
        self.count(row["condition"] == "solid", f"{row['name']}: {row['wall_s']:.2f} s, peak RSS {row['rss'] / MIB:.0f} MiB, report says {row['condition']}")
        self.check_output(row, out, expect_solid=True)
        return row

    def pcl_row(self):
        out = os.path.join(self.outd, "pcl.stl")
        cmd = [self.a.pcl_bin, self.pcd, out, "adaptive", "0", "0", f"{surface.HEIGHT / 2:g}"]
        row = {"name": "PCL OrganizedFastMesh (TRIANGLE_ADAPTIVE_CUT) → binary STL", "tool": "pcl", "fmt": "stl", "cmd": cmd, "runs": []}
        for _ in range(self.a.repeat):
            rm(out)
            r = measure(cmd, timeout=self.a.peer_cap, min_available=self.min_available)
            row["runs"].append(r)
            if not r.ok:
                break
        self.rows.append(row)
        last = row["runs"][-1]
        if not last.ok:
            row["error"] = last.why()
            self.count(False, f"{row['name']}: {row['error']}")
            return row
        row["wall_s"] = median([r.wall_s for r in row["runs"]])
        row["rss"] = max(r.maxrss for r in row["runs"])
        try:
            row["phases"] = json.loads(last.stdout.strip().splitlines()[-1])
        except (json.JSONDecodeError, IndexError):
            row["phases"] = {}
        self.count(True, f"{row['name']}: {row['wall_s']:.2f} s, peak RSS {row['rss'] / MIB:.0f} MiB")
        self.check_output(row, out, expect_solid=False)
        return row

    def open3d_row(self, name, mode, param, src, out, cap, note=None):
        cmd = [sys.executable, os.path.join(HERE, "open3d_run.py"), mode, str(param), src] + ([out] if out else [])
        row = {"name": name, "tool": "open3d", "fmt": "ply", "cmd": cmd, "runs": [], "note": note}
        if out:
            rm(out)
        r = measure(cmd, timeout=cap, min_available=self.min_available)
        row["runs"].append(r)
        self.rows.append(row)
        if not r.ok:
            row["error"] = r.why()
            row["wall_s"] = r.wall_s
            if r.killed == "timeout":
                # a cap hit is a figure (it took longer than the cap), not a harness failure
                log(f"note: {name}: {row['error']}")
                row["cap_hit"] = True
                return row
            self.count(False, f"{name}: {row['error']}")
            return row
        row["wall_s"], row["rss"] = r.wall_s, r.maxrss
        try:
            row["phases"] = json.loads(r.stdout.strip().splitlines()[-1])
        except (json.JSONDecodeError, IndexError):
            row["phases"] = {}
        self.count(True, f"{name}: {row['wall_s']:.2f} s, peak RSS {row['rss'] / MIB:.0f} MiB")
        if out:
            self.check_output(row, out, expect_solid=False)
        return row

    def peers(self, size):
        rows, cols = size
        if self.a.pcl_bin:
            self.pcl_row()
        else:
            self.skip("PCL OrganizedFastMesh", self.a.pcl_skip or "no PCL harness")
        if self.a.no_open3d:
            self.skip("Open3D", self.a.no_open3d)
            return
        cap = self.a.peer_cap
        for depth in (9, 10):
            self.open3d_row(f"Open3D Poisson depth {depth} → binary PLY", "poisson", depth, self.ply, os.path.join(self.outd, f"poisson{depth}.ply"), cap)
        # Ball pivoting: first on every stride-th row and column; on the full cloud only if the
        # subsample's time × the point ratio (BPA is at best linear) fits the cap.
        st = self.bpa_stride
        n_sub = len(range(0, rows, st)) * len(range(0, cols, st))
        sub = self.open3d_row(f"Open3D ball pivoting, every {st}th row and column ({fmt_samples(n_sub)} points) → binary PLY", "bpa",
                              f"{surface.max_spacing(rows, cols, st):.6g}", self.ply_sub, os.path.join(self.outd, "bpa-sub.ply"), self.a.bpa_cap,
                              note=f"radii = s·(1, 2, 4), s = {surface.max_spacing(rows, cols, st):.4g} (largest grid neighbour distance)")
        predicted = sub.get("wall_s", float("inf")) * (rows * cols) / n_sub
        name = f"Open3D ball pivoting, all {fmt_samples(rows * cols)} points → binary PLY"
        if sub.get("error") is None and predicted <= self.a.bpa_cap:
            self.open3d_row(name, "bpa", f"{surface.max_spacing(rows, cols):.6g}", self.ply, os.path.join(self.outd, "bpa.ply"), self.a.bpa_cap,
                            note=f"radii = s·(1, 2, 4), s = {surface.max_spacing(rows, cols):.4g}")
        else:
            why = (f"the subsample took {sub.get('wall_s', float('nan')):.0f} s; × {rows * cols / n_sub:.0f} points predicts "
                   f"{predicted:.0f} s > the cap {self.a.bpa_cap:.0f} s") if sub.get("error") is None else "the subsample did not finish"
            self.skip(name, why)
            self.rows.append({"name": name, "tool": "open3d", "skipped": why})
        self.open3d_row("Open3D estimate_normals (KNN 30), timing only", "normals", 30, self.ply, None, cap,
                        note="not used by the reconstructions (they get the analytic normals)")

    # --- streaming ---------------------------------------------------------------------------

    def predict_rss(self, n):
        """Peak RSS predicted at n samples from the streaming runs so far: the line through the two
        largest (a binary that streams has a flat line and runs at any size); from one run, n × its
        bytes per sample, and only for a binary without the streaming flags. (None, _) when there is
        no basis."""
        done = sorted((s["samples"], s["rss"]) for s in self.stream if "rss" in s)
        if len(done) >= 2:
            (n0, r0), (n1, r1) = done[-2], done[-1]
            slope = (r1 - r0) / (n1 - n0)
            return r1 + slope * (n - n1), f"the line through the {fmt_samples(n0)} and {fmt_samples(n1)} runs ({slope:.0f} B/sample)"
        if len(done) == 1 and not self.stream_supported():
            return done[0][1] / done[0][0] * n, (f"this binary has no {' '.join(self.flag_notes['stream_flags'])}: the "
                                                 f"{fmt_samples(done[0][0])} run's {done[0][1] / done[0][0]:.0f} B/sample")
        return None, ""

    def stream_rows(self, sizes):
        self.stream = []
        for size in sizes:
            rows, cols = size
            n = rows * cols
            tag = f"{rows}x{cols}"
            path = os.path.join(self.data, f"stream-{tag}.f32.npy")
            row = {"name": f"stream {fmt_size(size)} ({fmt_samples(n)} samples)", "size": size, "samples": n}
            self.stream.append(row)
            need = 4 * n + 128
            free = shutil.disk_usage(self.data).free
            have = os.path.exists(path) and os.path.exists(path + ".params.json")
            if not have and free < need + 2 * GIB:
                row["skipped"] = f"disk: {need / GIB:.1f} GiB needed + 2 GiB margin, {free / GIB:.1f} GiB free"
                self.skip(row["name"], row["skipped"])
                continue
            predicted, basis = self.predict_rss(n)
            if predicted is not None and predicted > 0.75 * mem_available():
                row["skipped"] = (f"{basis} predicts {predicted / GIB:.0f} GiB peak RSS > 75 % of the {mem_available() / GIB:.0f} GiB available")
                self.skip(row["name"], row["skipped"])
                continue
            t0 = time.perf_counter()
            made = self.cached(path, self.params("scan-f32", size), lambda: surface.write_scan(path, rows, cols, np.float32, self.a.noise, self.a.seed))
            row["data_s"] = time.perf_counter() - t0
            log(f"data: {fmt_size(size)} float32 scan {'made' if made else 'cached'} ({4 * n / MIB:.0f} MiB) in {row['data_s']:.1f} s")
            cmd = [self.bin, "reconstruct", path, "-o", "-", "--output-format", "ply"] + self.flags + self.stream_flags
            row["cmd"] = cmd
            # As the other orgmesh rows: the median of the repeats (a sub-second run is mostly the
            # shared machine's noise), peak RSS the largest.
            runs = []
            for _ in range(max(1, self.a.repeat)):
                r = measure(cmd, stdout_path="-null", timeout=self.a.stream_cap, min_available=self.min_available)
                runs.append(r)
                if not r.ok:
                    break
            row["run"] = runs[-1]
            if not runs[-1].ok:
                row["error"] = runs[-1].why()
                self.count(False, f"{row['name']}: {row['error']}")
            else:
                row["runs_s"] = [x.wall_s for x in runs]
                row["wall_s"], row["rss"] = statistics.median(row["runs_s"]), max(x.maxrss for x in runs)
                row["ns_per_sample"] = row["wall_s"] / n * 1e9
                self.count(True, f"{row['name']} → PLY on /dev/null: {row['wall_s']:.2f} s (runs {', '.join(f'{x:.2f}' for x in row['runs_s'])}), {row['ns_per_sample']:.0f} ns/sample, peak RSS {row['rss'] / MIB:.0f} MiB")
            if n >= 10_000_000 and not self.a.keep_data:
                rm(path)
                rm(path + ".params.json")
                rm(os.path.splitext(path)[0] + ".json")

    # --- acceptance ------------------------------------------------------------------------------

    def row(self, tool, fmt=None, prefix=None):
        for r in self.rows:
            if r.get("tool") == tool and (fmt is None or r.get("fmt") == fmt) and (prefix is None or r["name"].startswith(prefix)):
                return r
        return None

    def acceptance(self):
        lines = []
        judged = tuple(self.a.size) == ACCEPT_SIZE and not self.a.smoke
        size_note = "" if judged else f" (not judged: size {fmt_size(self.a.size)}, the line is about {fmt_size(ACCEPT_SIZE)})"
        for fmt in ("stl", "ply"):
            r = self.row("orgmesh", fmt)
            line = f"6 M-sample object scan, NPY → binary {fmt.upper()}: whole process ≤ {FLOOR_RATIO_MAX:g}× a plain buffered write of the same bytes, peak RSS ≤ 1 GB"
            if r is None or "wall_s" not in r:
                lines.append((line, "not run" if r is None else r.get("error", "failed"), "FAIL"))
                continue
            ratio = r["wall_s"] / r["floor_s"]
            ok = ratio <= FLOOR_RATIO_MAX and r["rss"] <= OBJECT_RSS_MAX and r.get("condition") == "solid"
            fig = (f"{r['wall_s']:.2f} s / {r['floor_s']:.4g} s = **{ratio:.1f}×**; peak RSS {r['rss'] / 1e6:.0f} MB "
                   f"({r['rss'] / MIB:.0f} MiB); {r.get('condition')}")
            lines.append((line, fig + size_note, ("PASS" if ok else "FAIL") if judged else "not judged"))
        # streaming
        line = (f"Streaming {', '.join(fmt_size(s) for s in ACCEPT_STREAM)} → binary PLY: ns/sample max/min ≤ {STREAM_LINEARITY_MAX:.2f}, "
                f"peak RSS max/min ≤ {STREAM_RSS_SPREAD_MAX:.2f}")
        st = getattr(self, "stream", [])
        done = [s for s in st if "wall_s" in s]
        if not st:
            lines.append((line, "not run (--skip-stream)", "FAIL"))
        else:
            ns = [s["ns_per_sample"] for s in done]
            rs = [s["rss"] for s in done]
            lin = max(ns) / min(ns) if len(ns) >= 2 else float("nan")
            spread = max(rs) / min(rs) if len(rs) >= 2 else float("nan")
            missing = [s["name"] for s in st if "wall_s" not in s]
            fig = f"{len(done)} of {len(st)} sizes ran; ns/sample max/min = **{lin:.2f}**, RSS max/min = **{spread:.2f}**"
            if missing:
                fig += "; not run: " + ", ".join(missing)
            judged_s = [tuple(s["size"]) for s in st] == ACCEPT_STREAM and not self.a.smoke
            ok = not missing and len(done) >= 3 and lin <= STREAM_LINEARITY_MAX and spread <= STREAM_RSS_SPREAD_MAX
            lines.append((line, fig, ("PASS" if ok else "FAIL") if judged_s else "not judged (other sizes)"))
        # PCL
        line = f"Versus PCL OrganizedFastMesh on the same grid: orgmesh's closed solid written ≥ {PCL_RATIO_MIN:g}× faster (both binary STL)"
        o, p = self.row("orgmesh", "stl"), self.row("pcl")
        if o is None or p is None or "wall_s" not in o or "wall_s" not in p:
            lines.append((line, "not run" if p is None else p.get("error", "orgmesh or PCL row failed"), "FAIL"))
        else:
            ratio = p["wall_s"] / o["wall_s"]
            lines.append((line, f"PCL {p['wall_s']:.2f} s / orgmesh {o['wall_s']:.2f} s = **{ratio:.2f}×**" + size_note,
                          ("PASS" if ratio >= PCL_RATIO_MIN else "FAIL") if judged else "not judged"))
        # Poisson 10
        line = f"Versus Open3D Poisson depth 10: ≥ {POISSON_RATIO_MIN:g}× faster (both binary PLY) with lower distance to the truth"
        o, q = self.row("orgmesh", "ply"), self.row("open3d", prefix="Open3D Poisson depth 10")
        if o is None or q is None or "wall_s" not in o or "dist" not in q or "dist" not in o:
            lines.append((line, "not run" if q is None else q.get("error", "orgmesh or Poisson row failed"), "FAIL"))
        else:
            ratio = q["wall_s"] / o["wall_s"]
            keys = [(d, s) for d in ("mesh_to_truth", "truth_to_mesh") for s in ("mean", "p99")]
            lower = all(o["dist"][d][s] < q["dist"][d][s] for d, s in keys)
            fig = (f"Poisson {q['wall_s']:.1f} s / orgmesh {o['wall_s']:.2f} s = **{ratio:.1f}×**; distance (mean, p99; mesh→truth | truth→mesh): "
                   f"orgmesh {o['dist']['mesh_to_truth']['mean']:.2g}, {o['dist']['mesh_to_truth']['p99']:.2g} | "
                   f"{o['dist']['truth_to_mesh']['mean']:.2g}, {o['dist']['truth_to_mesh']['p99']:.2g}; Poisson "
                   f"{q['dist']['mesh_to_truth']['mean']:.2g}, {q['dist']['mesh_to_truth']['p99']:.2g} | "
                   f"{q['dist']['truth_to_mesh']['mean']:.2g}, {q['dist']['truth_to_mesh']['p99']:.2g} ({'all four lower' if lower else 'not all lower'})")
            lines.append((line, fig + size_note, ("PASS" if ratio >= POISSON_RATIO_MIN and lower else "FAIL") if judged else "not judged"))
        # CI
        line = "CI runs a small-size smoke of benches/compare"
        ta = os.path.join(self.a.root, "verify", "test-all")
        has = os.path.exists(ta) and "benches/compare --smoke" in open(ta).read()
        lines.append((line, "verify/test-all step `compare-smoke` runs `benches/compare --smoke`" if has else "no compare-smoke step in verify/test-all",
                      "PASS" if has else "FAIL"))
        self.accept = lines
        for line, fig, verdict in lines:
            log(f"acceptance {verdict}: {line}: {fig.replace('**', '')}")

    # --- report ------------------------------------------------------------------------------

    def machine(self):
        cpu = "?"
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
        osr = "?"
        if os.path.exists("/etc/os-release"):
            for line in open("/etc/os-release"):
                if line.startswith("PRETTY_NAME="):
                    osr = line.split("=", 1)[1].strip().strip('"')

        def ver(mod):
            try:
                import importlib.metadata as md
                return md.version(mod)
            except Exception:
                return "not installed"

        return [("CPU", cpu), ("cores (nproc)", str(os.cpu_count())), ("memory", f"{mem_total() / GIB:.1f} GiB"),
                ("kernel", platform.release()), ("OS", osr),
                ("load average at start / end", f"{self.load_start[0]:.2f} / {os.getloadavg()[0]:.2f} (1 min; the machine is shared)"),
                ("orgmesh", f"{self.orgmesh_version} ({self.bin})"), ("PCL", self.a.pcl_version or "not used"),
                ("Open3D", ver("open3d-cpu") if not self.a.no_open3d else "not used"), ("Python", platform.python_version()),
                ("numpy / scipy / trimesh", f"{ver('numpy')} / {ver('scipy')} / {ver('trimesh')}")]

    def write_doc(self):
        a = self.a
        L = []
        rows, cols = a.size
        L.append("# orgmesh benchmarks: whole commands side by side")
        L.append("")
        L.append(f"Generated by `benches/compare` on {datetime.datetime.now().strftime('%Y-%m-%d %H:%M')} "
                 f"({(time.time() - self.t_start) / 60:.0f} min); do not edit by hand, rerun it. Command:")
        L.append("")
        L.append("```sh")
        L.append(a.command_line)
        L.append("```")
        L.append("")
        if a.smoke:
            L.append("**Smoke run** (tiny sizes): the figures show the harness works, they say nothing about speed.")
            L.append("")
        L.append("## Machine")
        L.append("")
        L.append("| | |")
        L.append("| --- | --- |")
        for k, v in self.machine():
            L.append(f"| {k} | {v} |")
        L.append("")
        L.append("## Acceptance (orgmesh issue 8, \"Performance and scale\")")
        L.append("")
        L.append("| line | measured | verdict |")
        L.append("| --- | --- | --- |")
        for line, fig, verdict in self.accept:
            L.append(f"| {line} | {fig} | **{verdict}** |")
        L.append("")
        fl = self.flag_notes
        if fl:
            L.append("Flags named in the harness's configuration that this binary does not have (run without them): " +
                     "; ".join(f"`ORGMESH_{k.upper()}`: {' '.join(v)}" for k, v in fl.items()) + ".")
            L.append("")
        L.append(f"## Object scan {fmt_size(a.size)} ({fmt_samples(rows * cols)} samples)")
        L.append("")
        L.append(self.data_text())
        L.append("")
        L.append("| tool → output | wall s | peak RSS MiB | output MB | triangles | orgmesh check | trimesh watertight | mesh→truth mean / p99 / max | truth→mesh mean / p99 / max |")
        L.append("| --- | ---: | ---: | ---: | ---: | --- | --- | --- | --- |")
        for r in self.rows:
            L.append(self.table_row(r))
        L.append("")
        L.append("Distances in scan units (mm), on the band z ∈ "
                 f"[{self.margin:g}, {surface.HEIGHT - self.margin:g}] ({self.n_mesh:,} mesh samples, {self.n_truth:,} truth samples; Method).")
        L.append("")
        notes = self.row_notes()
        if notes:
            L += notes
            L.append("")
        L.append("### Floors: a plain write of the same bytes")
        L.append("")
        L.append("| output | bytes | orgmesh s | buffered write s (1 MiB chunks) | orgmesh / write | dd if=/dev/zero bs=1M s | orgmesh / dd |")
        L.append("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for r in self.rows:
            if r.get("tool") == "orgmesh" and "floor_s" in r:
                dd = f"{r['dd_s']:.4g}" if r.get("dd_s") else "—"
                ddr = f"{r['wall_s'] / r['dd_s']:.1f}×" if r.get("dd_s") else "—"
                L.append(f"| {r['fmt'].upper()} | {r['floor_bytes']:,} | {r['wall_s']:.2f} | {r['floor_s']:.4g} | **{r['wall_s'] / r['floor_s']:.1f}×** | {dd} | {ddr} |")
        L.append("")
        L.append(f"{'Medians of ' + str(a.repeat) + ' runs each' if a.repeat > 1 else 'One run each'}, interleaved (orgmesh, write, dd); each run's target file removed before it.")
        L.append("")
        L.append("## Streaming: binary PLY to /dev/null")
        L.append("")
        st = getattr(self, "stream", None)
        if not st:
            L.append("Not run (`--skip-stream`).")
        else:
            L.append(f"`orgmesh reconstruct SCAN.f32.npy -o - --output-format ply {' '.join(self.flags + self.stream_flags)} > /dev/null`, "
                     f"{'the median of ' + str(self.a.repeat) + ' runs' if self.a.repeat > 1 else 'one run'} per size (peak RSS: the largest); float32 scans of the same surface (z step 200/rows, a full turn), written in row blocks through "
                     "a numpy memmap. All sizes stream to /dev/null (the same sink for all three, so the per-sample times compare).")
            L.append("")
            L.append("| size | samples | wall s | runs s | ns / sample | peak RSS MiB | note |")
            L.append("| --- | ---: | ---: | --- | ---: | ---: | --- |")
            for s in st:
                if "wall_s" in s:
                    L.append(f"| {fmt_size(s['size'])} | {s['samples']:,} | {s['wall_s']:.2f} | {', '.join(f'{x:.2f}' for x in s['runs_s'])} | {s['ns_per_sample']:.1f} | {s['rss'] / MIB:.0f} | |")
                else:
                    L.append(f"| {fmt_size(s['size'])} | {s['samples']:,} | — | — | — | — | {s.get('skipped') or s.get('error')} |")
        L.append("")
        if self.skips:
            L.append("## Not run")
            L.append("")
            for what, why in self.skips:
                L.append(f"- {what}: {why}")
            L.append("")
        L.append("## Method")
        L.append("")
        L += self.method_text()
        L.append("")
        os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
        with open(a.out, "w") as f:
            f.write("\n".join(L))
        log(f"report: {a.out}")

    def data_text(self):
        a = self.a
        rows, cols = a.size
        noise = (f"Scanner noise: Gaussian on the radius, σ = {a.noise:g} mm, seeded per row ({a.seed}); distances are to the noise-free truth."
                 if a.noise > 0 else "The data is noise-free (each sample exactly on the truth), so the distances are the reconstruction's own error.")
        return (f"Truth: r(θ, z) = 60 + 20 sin(πz/200) + 5 cos(5θ) + 0.3 sin(37θ + z/7), rows at z = i · {surface.HEIGHT / rows:g} "
                f"(z ∈ [0, 200)), a full turn of {cols} columns (θ step 360°/{cols}). {noise} The same points go to every tool: orgmesh "
                f"reads the float64 range matrix (NPY, sidecar `{{\"z_step\": {surface.HEIGHT / rows:g}}}`); PCL an organized binary PCD "
                f"(x y z float32, width {cols}, height {rows}); Open3D an unorganized binary PLY (x y z as doubles) **with the analytic "
                f"outward normals** (its normal estimation is timed on its own in the last Open3D row, and not used).")

    def table_row(self, r):
        if r.get("skipped"):
            return f"| {r['name']} | not run | | | | | | | {r['skipped']} |"
        if r.get("error") and "wall_s" not in r:
            return f"| {r['name']} | failed | | | | | | | {r['error']} |"
        if r.get("cap_hit"):
            return f"| {r['name']} | > {r['wall_s']:.0f} (cap) | | | | | | | {r['error']} |"

        def d3(d):
            return f"{d['mean']:.2g} / {d['p99']:.2g} / {d['max']:.2g}" if d.get("n") else "—"

        chk = r.get("check", {})
        cond = chk.get("condition") or "—"
        if chk.get("solid") is False and chk.get("boundary_edges"):
            cond += f" ({chk['boundary_edges']:,} boundary edges)"
        wt = "yes" if r.get("watertight") else ("no" if "watertight" in r else "—")
        dist = r.get("dist") or {}
        mt = d3(dist["mesh_to_truth"]) if dist else (r.get("analysis_error") or "—")
        tm = d3(dist["truth_to_mesh"]) if dist else ""
        ob = f"{r['out_bytes'] / 1e6:.1f}" if "out_bytes" in r else "—"
        tri = f"{r['faces']:,}" if "faces" in r else "—"
        rss = f"{r['rss'] / MIB:.0f}" if "rss" in r else "—"
        return f"| {r['name']} | {r['wall_s']:.2f} | {rss} | {ob} | {tri} | {cond} | {wt} | {mt} | {tm} |"

    def row_notes(self):
        out = []
        for r in self.rows:
            bits = []
            ph = r.get("phases") or {}
            if ph:
                bits.append(", ".join(f"{k.replace('_s', '')} {v:.2f} s" for k, v in ph.items() if k.endswith("_s")))
            if r.get("note"):
                bits.append(r["note"])
            if r.get("tool") == "orgmesh" and "wall_s" in r:
                bits.append(f"runs {', '.join(f'{x.wall_s:.2f}' for x in r['runs'])} s; report: {r.get('condition')}")
                bits.append(f"buffered writes {', '.join(f'{x:.3f}' for x in r['floor_all'])} s")
            if len(r.get("runs", [])) > 1 and r.get("tool") == "pcl":
                bits.append(f"runs {', '.join(f'{x.wall_s:.2f}' for x in r['runs'])} s")
            if "check_s" in r:
                bits.append(f"orgmesh check {r['check_s']:.1f} s")
            if bits:
                out.append(f"- {r['name']}: " + "; ".join(bits) + ".")
        return out

    def method_text(self):
        a = self.a
        return [
            "- **Whole processes.** Every figure but the buffered-write floor is one child process from fork to reap, started by "
            "`benches/peers/compare.py` through GNU time (`/usr/bin/time -f %M`): wall time by `time.perf_counter` around it, peak RSS "
            "GNU time's `%M`, i.e. `wait4`'s `ru_maxrss` of the command and any children it waited for (GNU time forks the command "
            "from its own small image; forked from the Python driver, a command would inherit the driver's RSS as its high-water mark). The same for orgmesh, dd, the PCL harness and the Open3D script (whose figure includes "
            "Python's start and `import open3d`; the phases each peer prints say how much). Warm page cache; `sync` (untimed) before "
            "every timed run, so that none pays for the writeback of the one before; no fsync inside any timed run.",
            (f"- **Repeats.** orgmesh (the streaming sizes too), the floors and PCL: median of {a.repeat} runs (peak RSS: the largest); Open3D: one run." if a.repeat > 1
             else "- **Repeats.** One run of everything."),
            "- **orgmesh**: `orgmesh reconstruct SCAN.npy -o OUT.stl|OUT.ply --json " + " ".join(self.flags + self.file_flags) +
            "` (the limits raised for 6 M samples; `--json` prints the report, whose `condition` must be `solid`).",
            "- **Floor**: orgmesh's output read into memory (untimed), then written to a new file by Python's buffered writer in 1 MiB "
            "writes, timed from open to close; a second floor is `dd if=/dev/zero bs=1M` of the same size, as a process.",
            f"- **PCL**: `benches/peers/pcl_fast_mesh.cpp` (g++ -O2, PCL {a.pcl_version or '—'}): `loadPCDFile`, "
            "`OrganizedFastMesh<PointXYZ>` with TRIANGLE_ADAPTIVE_CUT, triangle pixel size 1, viewpoint on the axis at mid-height (0, 0, 100), "
            "shadowed faces dropped (PCL's default), `savePolygonFileSTL` binary. It meshes the grid as an image: no seam across the "
            "first and last column, no caps, so its surface is open.",
            "- **Open3D**: `benches/peers/open3d_run.py`: `read_point_cloud`, `create_from_point_cloud_poisson(depth)` with Open3D's "
            "defaults and no density trimming (so the result is its closed surface), `create_from_point_cloud_ball_pivoting` with radii "
            f"s·(1, 2, 4), s the largest grid-neighbour distance; ball pivoting first on every {self.a.bpa_stride}th row and column, then on "
            f"the full cloud only if the subsample's time scaled by the point count fits the cap ({a.bpa_cap:.0f} s); `write_triangle_mesh` binary PLY.",
            "- **Checks**: `orgmesh check FILE --json` (solid = closed, manifold, oriented, no self-intersections) and trimesh "
            "`is_watertight` after merging coincident vertices (every edge in exactly two faces), for every output.",
            f"- **Distance to the truth** (`benches/peers/metrics.py`), the same for every output, on the band z ∈ [{self.margin:g}, "
            f"{surface.HEIGHT - self.margin:g}] (the tools end the tube differently: orgmesh with caps, Poisson with a bulge, PCL and "
            f"ball pivoting open; ends are not deviations from r(θ, z)). mesh→truth: {self.n_mesh:,} points sampled uniformly by area on "
            "the mesh, each point's first-order distance |ρ − r(θ, z)| / |∇(ρ − r)| at its cylindrical (ρ, θ, z). truth→mesh: "
            f"{self.n_truth:,} points uniform by area on the truth, each point's exact distance to the nearest triangle (k-d trees over "
            "triangle centroids per size class, queried with a radius that no nearer triangle can lie outside). Mean, 99th percentile "
            "and max of each.",
            "- **Streaming**: `-o - --output-format ply` to /dev/null with the streaming flags (`ORGMESH_STREAM_FLAGS`, default "
            "`--stream`; a flag the binary's `reconstruct --help` does not list is dropped and said). Linearity = max/min of ns per "
            "sample across the sizes (PASS ≤ 1.20), RSS spread = max/min of peak RSS (PASS ≤ 1.10). A size is not run where the peak "
            "RSS predicted from the smaller runs (the line through the two largest; from a single run, its bytes per sample, only for a "
            "binary without the streaming flags) exceeds 75 % of the available memory.",
            f"- **Safety**: a watchdog kills a child when the machine's MemAvailable falls below {a.min_available_gib:g} GiB (shared "
            "machine), or at its time cap; such a row says so.",
            "- **Acceptance bounds**: orgmesh/floor ≤ 2 and peak RSS ≤ 10⁹ bytes; streaming as above; PCL time / orgmesh STL time ≥ 3; "
            "Poisson 10 time / orgmesh PLY time ≥ 50 and orgmesh's mean and p99 lower in both directions.",
        ]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--root", required=True)
    p.add_argument("--orgmesh", required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--command-line", required=True)
    p.add_argument("--work", required=True)
    p.add_argument("--smoke", action="store_true")
    p.add_argument("--size", type=parse_size, default=(2000, 3000))
    p.add_argument("--stream-sizes", type=parse_sizes, default=ACCEPT_STREAM)
    p.add_argument("--skip-peers", action="store_true")
    p.add_argument("--skip-stream", action="store_true")
    p.add_argument("--pcl-bin", default="")
    p.add_argument("--pcl-skip", default="")
    p.add_argument("--pcl-version", default="")
    p.add_argument("--no-open3d", default="", help="reason Open3D is not used (empty: use it)")
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--noise", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=8)
    p.add_argument("--samples", type=lambda s: tuple(int(x) for x in s.split(",")), default=(1_000_000, 200_000))
    p.add_argument("--margin", type=float, default=10.0)
    p.add_argument("--bpa-stride", type=int, default=4)
    p.add_argument("--bpa-cap", type=float, default=1200.0)
    p.add_argument("--peer-cap", type=float, default=3600.0)
    p.add_argument("--orgmesh-cap", type=float, default=1800.0)
    p.add_argument("--stream-cap", type=float, default=3600.0)
    p.add_argument("--check-cap", type=float, default=1200.0)
    p.add_argument("--min-available-gib", type=float, default=2.0)
    p.add_argument("--keep-data", action="store_true")
    p.add_argument("--strict", action="store_true")
    a = p.parse_args()
    if a.skip_peers:
        a.pcl_bin, a.pcl_skip, a.no_open3d = "", "--skip-peers", "--skip-peers"

    h = Harness(a)
    h.probe_orgmesh()
    h.make_object_data(a.size)
    h.orgmesh_file_row("stl")
    h.orgmesh_file_row("ply")
    if a.skip_peers:
        h.skip("PCL and Open3D", "--skip-peers")
    else:
        h.peers(a.size)
    if a.skip_stream:
        h.skip("streaming rows", "--skip-stream")
    else:
        h.stream_rows(a.stream_sizes)
    h.acceptance()
    h.write_doc()
    h.count(os.path.exists(a.out), f"report written ({a.out})")
    label = "compare-smoke" if a.smoke else "compare"
    log(f"{label}: {h.passed} passed, {h.failed} failed")
    verdicts = [v for _, _, v in h.accept]
    if a.strict and "FAIL" in verdicts:
        return 1
    return 1 if h.failed else 0


if __name__ == "__main__":
    sys.exit(main())
