"""Tests of the orgmesh Python package against the CLI (target/release/orgmesh).

Run from the repository root with the wheel installed: `python -m pytest python/tests`.
The CLI binary is taken from $ORGMESH_CLI, else target/release/orgmesh.
"""

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import orgmesh

ROOT = Path(__file__).resolve().parents[2]
CLI = Path(os.environ.get("ORGMESH_CLI", ROOT / "target" / "release" / "orgmesh"))
FRAN = ROOT / "fixtures" / "real" / "cyberware-fran" / "fran_cut"


def cli(*args, cwd=None):
    """Runs the CLI; returns its wall time in seconds (fails the test on a non-zero exit)."""
    if not CLI.exists():
        pytest.fail(f"the CLI binary {CLI} is missing: build it first (cargo build --release)")
    t0 = time.perf_counter()
    p = subprocess.run([str(CLI), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    dt = time.perf_counter() - t0
    assert p.returncode == 0, f"orgmesh {' '.join(map(str, args))} failed: {p.stderr}"
    return dt


def vase(rows=40, cols=90, r0=20.0, lobes=5, amp=2.0):
    """A lobed vase: radius 20 ± 2 with 5 lobes, bulging along z."""
    theta = np.arange(cols) * 2 * np.pi / cols
    z = np.linspace(0.0, 1.0, rows)[:, None]
    return r0 + amp * np.cos(lobes * theta)[None, :] + 3.0 * np.sin(np.pi * z)


# --- fran_cut: the Python package gives the CLI's solid ---


@pytest.fixture(scope="module")
def fran_cli(tmp_path_factory):
    d = tmp_path_factory.mktemp("fran")
    # The package builds the mesh in memory, as the CLI's --stream=never does: the same bits.
    # (The CLI's streamed path writes the same file; its check sums the volume band by band,
    # which can differ in the last bits: test_fran_cut_streamed_cli_agrees.)
    cli("reconstruct", FRAN, "-o", d / "x.ply", "--faces", "polygons", "--report", d / "r.json", "--stream=never")
    return d, json.loads((d / "r.json").read_text())


@pytest.fixture(scope="module")
def fran_solid():
    radii, meta, status = orgmesh.read_scan(FRAN)
    assert isinstance(radii, np.ndarray) and radii.dtype == np.float64 and radii.shape == (512, 512)
    return orgmesh.reconstruct(radii, mask=status, **meta)


def test_fran_cut_volume_equals_cli(fran_cli, fran_solid):
    _, report = fran_cli
    assert fran_solid.volume == report["volume"]  # bit for bit, not approximately
    assert fran_solid.area == report["area"]
    assert fran_solid.condition == report["condition"] == "solid"


def test_fran_cut_streamed_cli_agrees(tmp_path, fran_cli, fran_solid):
    d, _ = fran_cli
    cli("reconstruct", FRAN, "-o", tmp_path / "s.ply", "--faces", "polygons", "--report", tmp_path / "s.json")
    report = json.loads((tmp_path / "s.json").read_text())
    assert report["streamed"] is True
    assert (tmp_path / "s.ply").read_bytes() == (d / "x.ply").read_bytes()
    assert abs(report["volume"] - fran_solid.volume) <= 1e-12 * fran_solid.volume
    assert abs(report["area"] - fran_solid.area) <= 1e-12 * fran_solid.area


def test_fran_cut_faces_and_vertices_bit_identical_to_cli(fran_cli, fran_solid):
    d, _ = fran_cli
    written = orgmesh.read_mesh(d / "x.ply")
    assert set(written.faces) == set(fran_solid.faces) == {3, 4}
    for n, f in fran_solid.faces.items():
        assert f.dtype == np.int64 and f.shape[1] == n
        assert np.array_equal(f, written.faces[n]), f"{n}-gons differ"
    assert np.array_equal(fran_solid.face_sizes, written.face_sizes)  # the same face order
    assert np.array_equal(fran_solid.vertices, written.vertices)  # PLY stores the doubles


def test_fran_cut_report_has_the_cli_keys(fran_cli, fran_solid):
    _, report = fran_cli
    ours = fran_solid.report
    # What the CLI adds about its files and run; everything else is summary() in both.
    assert set(report) - set(ours) == {"output_faces", "seconds", "input", "output", "orgmesh_report"}
    for k, v in ours.items():
        if k == "warnings":  # the CLI names the input file before each sentence
            assert [w.split(": ", 1)[1] for w in report[k]] == v and v
        else:
            assert report[k] == v, k


def test_fran_cut_from_the_cli_npy(tmp_path, fran_solid):
    # The scan as the CLI writes it (import → NPY with NaN voids + sidecar), read by numpy alone.
    cli("import", FRAN, "-o", tmp_path / "fran.npy")
    radii = np.load(tmp_path / "fran.npy")
    meta = json.loads((tmp_path / "fran.json").read_text())
    s = orgmesh.reconstruct(radii, theta_step=meta["theta_step_deg"], z_step=meta["z_step"], theta0=meta["theta0_deg"], z0=meta["z0"])
    assert s.volume == fran_solid.volume
    for n in fran_solid.faces:
        assert np.array_equal(s.faces[n], fran_solid.faces[n])


# --- 6 M samples: the binding costs no time over the CLI ---


def test_six_million_samples_within_the_cli_time(tmp_path):
    rows, cols = 2000, 3000
    radii = vase(rows, cols)
    np.save(tmp_path / "big.npy", radii)
    cli_times, py_times, py_rec = [], [], []
    for _ in range(2):  # alternate, keep the best of each: the machine is shared
        # The same work: the mesh built in memory (the streamed CLI, which never holds it, is
        # faster still: docs/BENCHMARKS.md).
        cli_times.append(cli("reconstruct", tmp_path / "big.npy", "--max-samples", "8M", "-o", tmp_path / "cli.ply", "--report", tmp_path / "r.json", "--stream=never"))
        t0 = time.perf_counter()
        s = orgmesh.reconstruct(radii)
        t1 = time.perf_counter()
        s.save(tmp_path / "py.ply")
        py_times.append(time.perf_counter() - t0)
        py_rec.append(t1 - t0)
        del s
    report = json.loads((tmp_path / "r.json").read_text())
    ratio = min(py_times) / min(cli_times)
    print(f"\n6M samples ({rows}×{cols}): CLI {min(cli_times):.2f} s (process: read NPY, reconstruct, write PLY; its report: {report['seconds']:.2f} s); "
          f"Python {min(py_times):.2f} s (reconstruct {min(py_rec):.2f} s + save PLY); ratio {ratio:.3f}")
    assert report["rows"] * report["cols"] == rows * cols
    assert ratio <= 1.5, f"Python took {ratio:.2f}× the CLI's time"


# --- hand-over without copies, GIL ---


def test_vertices_are_handed_over_without_a_copy():
    s = orgmesh.reconstruct(vase())
    v = s.vertices
    assert v.__array_interface__["data"][0] == s._buffer_address  # Rust's buffer, not a copy
    assert not v.flags.writeable and v.flags.c_contiguous and v.dtype == np.float64 and v.shape[1] == 3
    assert not isinstance(v.base, np.ndarray)  # owned by the Rust container, no numpy copy in between
    assert s.vertices is v  # the same array on every access


def test_the_gil_is_released_while_reconstructing():
    radii = vase(1000, 1000)
    ticks, done = [0], threading.Event()

    def work():
        orgmesh.reconstruct(radii)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks[0] += 1
    t.join()
    # With the GIL held for the whole call the loop could not run at all meanwhile.
    assert ticks[0] > 10_000, ticks[0]


# --- errors carry the library's sentence ---


def test_all_void_scan_raises_orgmesh_error():
    with pytest.raises(orgmesh.OrgmeshError, match=r"every one of the 32 samples is void \(NaN, non-finite, r <= 0 or beyond the sensor range\)"):
        orgmesh.reconstruct(np.full((4, 8), np.nan))
    assert issubclass(orgmesh.OrgmeshError, ValueError)


def test_wide_cells_and_bad_options_raise_orgmesh_error():
    with pytest.raises(orgmesh.OrgmeshError, match="cells must span less than 180°"):
        orgmesh.reconstruct(np.full((3, 2), 5.0), theta_step=200.0, closure="sector")
    with pytest.raises(orgmesh.OrgmeshError, match=r"kind \"pentagon\" is not a mesh kind"):
        orgmesh.reconstruct(vase(), kind="pentagon")
    with pytest.raises(orgmesh.OrgmeshError, match="voids: "):
        orgmesh.reconstruct(vase(), voids="guess")
    with pytest.raises(orgmesh.OrgmeshError, match=r"mask value 7 at \(row 0, column 0\) is not a status code"):
        orgmesh.reconstruct(vase(), mask=np.full(vase().shape, 7, dtype=np.uint8))
    with pytest.raises(orgmesh.OrgmeshError, match='unknown scan metadata keyword "z_stepp"'):
        orgmesh.filter(vase(), ["median:3"], z_stepp=1.0)


def test_file_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="no-such.npy"):
        orgmesh.read_scan(tmp_path / "no-such.npy")
    (tmp_path / "junk.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(orgmesh.OrgmeshError, match=r"junk.obj line 2: face index 3 is out of range \(file has 1 vertices\)"):
        orgmesh.read_mesh(tmp_path / "junk.obj")
    s = orgmesh.reconstruct(vase())
    with pytest.raises(orgmesh.OrgmeshError, match=r"unknown output format \(use .stl"):
        s.save(tmp_path / "x.dxf")


# --- save() round trips ---


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "off", "3mf"])
def test_save_round_trips(tmp_path, ext):
    s = orgmesh.reconstruct(vase(), z_step=0.5)
    info = s.save(tmp_path / f"v.{ext}")
    assert info["faces"] == "triangles" and info["warnings"] == []
    back = orgmesh.read_mesh(tmp_path / f"v.{ext}")
    assert back.condition == "solid"
    tol = 1e-6 if ext == "stl" else 1e-12  # STL holds float32
    assert abs(back.volume - s.triangulated_volume) <= tol * s.volume
    assert set(back.faces) == {3}


@pytest.mark.parametrize("ext", ["obj", "ply", "off"])
def test_save_polygons_round_trips_exactly(tmp_path, ext):
    s = orgmesh.reconstruct(vase(), kind="hex", sampling="interlaced")
    s.save(tmp_path / f"h.{ext}", faces="polygons")
    back = orgmesh.read_mesh(tmp_path / f"h.{ext}")
    assert set(back.faces) == set(s.faces) and 6 in s.faces
    for n in s.faces:
        assert np.array_equal(back.faces[n], s.faces[n])
    assert back.volume == pytest.approx(s.volume, rel=1e-12)


def test_save_step_and_boundary_meshes(tmp_path):
    s = orgmesh.reconstruct(vase(12, 24))
    info = s.save(tmp_path / "v.step")
    assert info["format"] == "STEP" and info["step"]["faces"] > 0
    assert (tmp_path / "v.step").read_text().startswith("ISO-10303-21;")
    info = s.save(tmp_path / "v.msh")
    assert (tmp_path / "v.msh").read_text().startswith("$MeshFormat") and info["boundary_mesh"]["faces"] == s.triangulated().face_count
    info = s.save(tmp_path / "v.vtu", bem_elements=200)
    assert "<VTKFile" in (tmp_path / "v.vtu").read_text() and 100 < info["boundary_mesh"]["faces"] < 400


def test_solid_meta_colour_and_status():
    radii = vase(20, 36)
    radii[5, 7] = np.nan
    rgb = np.zeros(radii.shape + (3,), dtype=np.uint8)
    rgb[..., 0] = 200
    s = orgmesh.reconstruct(radii, rgb=rgb, units="cm", voids="interpolate")
    assert s.report["units"] == "cm" and s.report["voids_filled"] == 1
    assert s.status[5, 7] == orgmesh.STATUS_CODES["filled"] and np.isfinite(s.radii[5, 7])
    assert s.colors is not None and s.colors.shape == s.vertices.shape and (s.colors[:, 0] == 200).all()


# --- readers, scanner, operators ---


def test_scan_mesh_of_a_solid_rebuilds_it(tmp_path):
    s = orgmesh.reconstruct(vase(60, 120), z_step=0.5)
    radii, meta, info = orgmesh.scan_mesh(s.triangulated(), 60, 120)
    assert info["stats"]["misses"] == 0
    again = orgmesh.reconstruct(radii, **{k: v for k, v in meta.items() if k != "rgb"})
    assert again.condition == "solid"
    assert again.volume == pytest.approx(s.volume, rel=0.02)
    s.save(tmp_path / "v.ply")
    r2, _, _ = orgmesh.scan_mesh(tmp_path / "v.ply", 60, 120)  # a path works too
    assert np.allclose(r2, radii)


def test_filter_replaces_a_spike_and_modify_lengthens():
    radii = vase(40, 90)
    radii[20, 30] *= 3.0
    out, status, steps = orgmesh.filter(radii, ["spikes"])
    assert status[20, 30] == orgmesh.STATUS_CODES["replaced"] and abs(out[20, 30] - radii[20, 29]) < 1.0
    assert steps[0]["step"] == "spikes" and steps[0]["changed"] >= 1
    m, _, changed = orgmesh.modify(vase(40, 90), "gauss:5x5:+0.2", at=(20, 45))
    assert changed["changed"] > 0 and m[20, 45] == pytest.approx(vase(40, 90)[20, 45] * 1.2, rel=1e-9)


def test_import_cloud_reads_a_point_cloud(tmp_path):
    theta = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    pts = np.array([[10 * np.cos(t), 10 * np.sin(t), z] for z in np.linspace(0, 20, 41) for t in theta])
    np.savetxt(tmp_path / "c.xyz", pts)
    radii, meta, status, info = orgmesh.import_cloud(tmp_path / "c.xyz", theta_step=2.0, z_step=1.0)
    assert info["format"] == "xyz" and info["points"] == len(pts)
    assert np.nanmax(np.abs(radii - 10.0)) < 1e-9
    assert orgmesh.reconstruct(radii, mask=status, **meta).condition == "solid"


def test_fragment_fills_a_notch():
    restored = np.full((30, 60), 10.0)
    original = restored.copy()
    original[10:20, 20:30] = 9.0
    whole, parts, report = orgmesh.fragment(original, restored)
    assert len(parts) == 1 and whole.condition == "solid" and report["resampled"] is False
    # The notch: 10 rows × 10 columns of annulus between r 9 and 10, rows z 1 apart, 6° steps.
    assert 0.5 * 10 * 10 * (100 - 81) * np.radians(6.0) * 0.5 < whole.volume < 2 * 10 * 10 * (100 - 81) * np.radians(6.0) * 0.5


def test_check_and_triangulated():
    s = orgmesh.reconstruct(vase(), kind="hex", sampling="interlaced")
    t = s.triangulated()
    assert set(t.faces) == {3} and t.volume == pytest.approx(s.triangulated_volume, rel=1e-12)
    r = orgmesh.check(t)
    assert r["solid"] is True and r["self_intersections"] == 0


# --- interop ---


def test_to_trimesh():
    trimesh = pytest.importorskip("trimesh")
    s = orgmesh.reconstruct(vase())
    m = s.to_trimesh()
    assert isinstance(m, trimesh.Trimesh) and m.is_watertight
    assert m.volume == pytest.approx(s.triangulated_volume, rel=1e-9)


def test_interop_without_the_package_raises_import_error(monkeypatch):
    s = orgmesh.reconstruct(vase())
    monkeypatch.setitem(sys.modules, "open3d", None)  # makes `import open3d` fail
    monkeypatch.setitem(sys.modules, "trimesh", None)
    with pytest.raises(ImportError, match=r"to_open3d\(\) needs the open3d package \(pip install open3d\)"):
        s.to_open3d()
    with pytest.raises(ImportError, match=r"to_trimesh\(\) needs the trimesh package"):
        s.to_trimesh()
