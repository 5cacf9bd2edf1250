"""orgmesh: topology-first watertight solids from cylindrical range scans.

A turntable or head scanner measures, at height step ``i`` and angle step ``j``, the radial
distance ``r[i, j]`` of the surface from the axis. orgmesh assigns the face connectivity from
the grid alone, then slides each vertex along its ray to the measured distance (Doi & Sato,
organized meshing), so every reconstruction is a closed, oriented, manifold solid.

Quick start::

    import numpy as np, orgmesh
    theta = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    radii = 20 + 2 * np.cos(5 * theta)[None, :].repeat(100, axis=0)   # 100 rows × 360 columns
    solid = orgmesh.reconstruct(radii, z_step=0.5)                    # full turn: 1° steps
    print(solid.volume, solid.condition)                              # …, "solid"
    solid.save("vase.stl")

Functions: ``reconstruct`` (→ ``Solid``), ``read_scan``, ``import_cloud``, ``scan_mesh``
(the virtual scanner), ``filter`` / ``modify`` (matrix operators), ``fragment``,
``read_mesh`` and ``check``. Errors in the input raise ``OrgmeshError`` (a ``ValueError``)
with the library's sentence; missing files raise ``FileNotFoundError``/``OSError``.
The heavy work runs in Rust with the GIL released, so threads reconstruct in parallel.
"""

from ._orgmesh import (
    MESH_KINDS,
    STATUS_CODES,
    Mesh,
    OrgmeshError,
    Solid,
    __version__,
    check,
    filter,
    fragment,
    import_cloud,
    modify,
    read_mesh,
    read_scan,
    reconstruct,
    scan_mesh,
)

__all__ = [
    "MESH_KINDS",
    "STATUS_CODES",
    "Mesh",
    "OrgmeshError",
    "Solid",
    "__version__",
    "check",
    "filter",
    "fragment",
    "import_cloud",
    "modify",
    "read_mesh",
    "read_scan",
    "reconstruct",
    "scan_mesh",
]
