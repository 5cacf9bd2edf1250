"""Type stubs of orgmesh (the extension module orgmesh._orgmesh)."""

import os
from typing import Any, Dict, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
#: Status codes of a mask: {"valid": 0, "void": 1, "filled": 2, "replaced": 3}.
STATUS_CODES: Dict[str, int]
#: Mesh kinds `reconstruct` takes.
MESH_KINDS: List[str]

PathLike = Union[str, "os.PathLike[str]"]
Mode = Literal["object", "scene"]
Kind = Literal["quad", "tri", "tri-alt", "hex", "trapezoid", "rhombus", "mixed"]
Faces = Literal["triangles", "polygons"]
F64Matrix = npt.NDArray[np.float64]
U8Matrix = npt.NDArray[np.uint8]

class OrgmeshError(ValueError):
    """An input orgmesh refuses (a scan, an option, a file); the message is the library's sentence."""

class Mesh:
    """A polygon mesh whose vertex positions live in a (read-only) numpy array."""

    @property
    def vertices(self) -> F64Matrix:
        """n×3 float64 positions, handed over from Rust without a copy (read-only)."""
    @property
    def colors(self) -> Optional[U8Matrix]:
        """n×3 uint8 per-vertex colour, or None."""
    @property
    def faces(self) -> Dict[int, npt.NDArray[np.int64]]:
        """Faces by corner count, {3: (k×3), 4: (m×4), …}, each in face order, counter-clockwise from outside."""
    @property
    def face_sizes(self) -> npt.NDArray[np.int64]:
        """Corner count of each face, in face order."""
    @property
    def face_count(self) -> int: ...
    @property
    def volume(self) -> float:
        """Signed volume (positive for an outward closed solid)."""
    @property
    def area(self) -> float: ...
    @property
    def condition(self) -> str:
        """Graded validity: "solid", or the first grade failed ("empty", "irregular", "vertex_manifold", "outward", …)."""
    @property
    def report(self) -> Dict[str, Any]:
        """The validity analysis (keys of `orgmesh check --json`)."""
    @property
    def _buffer_address(self) -> int: ...
    def save(
        self, path: PathLike, *, faces: Faces = "triangles", ascii: bool = False, units: str = "mm", step_faces: Optional[int] = None
    ) -> Dict[str, Any]:
        """Write .stl .obj .ply .off .3mf or .step/.stp (by extension); returns what was written."""
    def triangulated(self) -> "Mesh":
        """The library's triangulation (what STL and 3MF receive)."""
    def to_trimesh(self) -> Any:
        """trimesh.Trimesh of the triangulated mesh (ImportError without trimesh)."""
    def to_open3d(self) -> Any:
        """open3d.geometry.TriangleMesh of the triangulated mesh (ImportError without open3d)."""

class Solid(Mesh):
    """A reconstructed solid: the organized polygons with the reconstruction's report."""

    @property
    def report(self) -> Dict[str, Any]:
        """The CLI's report keys: rows, cols, mode, kind, closure, vertices, faces, faces_by_sides, volume, area, condition, …, units."""
    @property
    def warnings(self) -> List[str]: ...
    @property
    def radii(self) -> F64Matrix:
        """The radii as reconstructed (voids filled, all-void border rows/columns trimmed)."""
    @property
    def status(self) -> U8Matrix:
        """Status codes of `radii` (0 valid, 1 void, 2 filled, 3 replaced)."""
    @property
    def triangulated_volume(self) -> float: ...
    def save(  # type: ignore[override]
        self,
        path: PathLike,
        *,
        faces: Faces = "triangles",
        ascii: bool = False,
        step_faces: Optional[int] = None,
        bem_elements: Optional[int] = None,
    ) -> Dict[str, Any]:
        """Write .stl .obj .ply .off .3mf, .step/.stp, or the BEM boundary mesh .msh/.vtu (by extension)."""

def reconstruct(
    radii: F64Matrix,
    *,
    theta_step: Optional[float] = None,
    z_step: Optional[float] = None,
    mode: Optional[Mode] = None,
    kind: Kind = "quad",
    voids: str = "inpaint",
    rgb: Optional[npt.NDArray[np.uint8]] = None,
    mask: Optional[U8Matrix] = None,
    theta0: Optional[float] = None,
    z0: Optional[float] = None,
    closure: Optional[Literal["auto", "full", "sector"]] = None,
    sampling: Optional[Literal["sequential", "interlaced"]] = None,
    units: Optional[str] = None,
    cutoff: Optional[float] = None,
    max_range: Optional[float] = None,
    full_turn_tolerance: Optional[float] = None,
    cap: Literal["fan", "polygon"] = "fan",
    shell: Optional[float] = None,
    hex_below: Optional[float] = None,
    regions: Optional[U8Matrix] = None,
    watermark: Optional[str] = None,
) -> Solid:
    """Reconstruct a watertight solid from a rows×cols radius matrix (row = height step, column = angle step)."""

def read_scan(
    path: PathLike, *, meta: Optional[PathLike] = None, format: Optional[str] = None, max_bytes: Optional[int] = None, max_samples: Optional[int] = None
) -> Tuple[F64Matrix, Dict[str, Any], U8Matrix]:
    """(radii, meta, status) of a scan file, as `orgmesh reconstruct` reads it; `reconstruct(radii, mask=status, **meta)`."""

def import_cloud(
    path: PathLike,
    *,
    axis: Optional[Sequence[float]] = None,
    axis_fit: bool = False,
    points_per_bin: Optional[float] = None,
    theta_step: Optional[float] = None,
    z_step: Optional[float] = None,
    format: Optional[str] = None,
    window: bool = False,
    depth_scale: Optional[float] = None,
    depth_offset: Optional[float] = None,
    meta: Optional[PathLike] = None,
    max_bytes: Optional[int] = None,
    max_samples: Optional[int] = None,
) -> Tuple[F64Matrix, Dict[str, Any], U8Matrix, Dict[str, Any]]:
    """(radii, meta, status, info) of a point cloud, Cyberware file or depth image, as `orgmesh import` makes it."""

def scan_mesh(
    mesh: Union[Mesh, PathLike],
    rows: int,
    cols: int,
    *,
    axis: Optional[Sequence[float]] = None,
    mode: Mode = "object",
    z_range: Optional[Tuple[float, float]] = None,
    theta0: float = 0.0,
    noise: float = 0.0,
    spikes: float = 0.0,
    spike_scale: float = 0.5,
    dropouts: float = 0.0,
    blur: int = 0,
    seed: int = 0,
    units: str = "mm",
) -> Tuple[F64Matrix, Dict[str, Any], Dict[str, Any]]:
    """The virtual scanner: (radii, meta, info) of a rows×cols scan of a closed mesh."""

def filter(
    radii: F64Matrix,
    ops: Optional[Sequence[Union[str, F64Matrix]]] = None,
    *,
    inpaint: Optional[str] = None,
    rgb: Optional[npt.NDArray[np.uint8]] = None,
    mask: Optional[U8Matrix] = None,
    **meta: Any,
) -> Tuple[F64Matrix, U8Matrix, List[Dict[str, Any]]]:
    """Matrix operators (default: denoise), then an optional void fill: (radii, status, steps)."""

def modify(
    radii: F64Matrix,
    op: str,
    *,
    at: Optional[Tuple[int, int]] = None,
    at_pos: Optional[Tuple[float, float]] = None,
    rgb: Optional[npt.NDArray[np.uint8]] = None,
    mask: Optional[U8Matrix] = None,
    **meta: Any,
) -> Tuple[F64Matrix, U8Matrix, Dict[str, Any]]:
    """A located shape edit PROFILE:RxC:AMOUNT at a sample or position: (radii, status, changed)."""

def fragment(
    original: F64Matrix,
    restored: F64Matrix,
    *,
    clearance: float = 0.0,
    min_thickness: float = 0.0,
    max_tilt_factor: float = 4.0,
    mode: Mode = "object",
    original_mask: Optional[U8Matrix] = None,
    restored_mask: Optional[U8Matrix] = None,
    original_meta: Optional[Dict[str, Any]] = None,
    restored_meta: Optional[Dict[str, Any]] = None,
) -> Tuple[Mesh, List[Mesh], Dict[str, Any]]:
    """The printable fragment restored − original: (whole mesh, parts, report)."""

def read_mesh(path: PathLike, *, max_bytes: Optional[int] = None, max_vertices: Optional[int] = None, max_faces: Optional[int] = None) -> Mesh:
    """Read STL, OBJ, PLY, OFF or 3MF (format from content, then extension)."""

def check(mesh: Mesh) -> Dict[str, Any]:
    """`orgmesh check --json` of a mesh: the report, with `solid` True for a valid solid."""
