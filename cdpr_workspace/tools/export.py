"""Hull meshes as files CAD and mesh tools open: binary STL, ASCII PLY, OBJ.

The hull of a spatial robot is a closed triangle mesh (the subdivided
octahedron mapped radially), every edge shared by exactly two triangles, the
triangles counter-clockwise seen from outside.
"""

from __future__ import annotations

import struct

import numpy as np

from ..core.errors import CdprError

FORMATS = ("stl", "ply", "obj")


def hull_mesh(model) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (V, 3) in metres, triangles (T, 3)) of a spatial hull; refuses empty or planar hulls."""
    hull = model.hull
    if hull.planar:
        raise CdprError("mesh export needs a spatial robot; for planar robots use `render` or the volume command")
    if not hull.center_inside:
        raise CdprError(f"no hull to export: {hull.message}")
    return hull.vertices, hull.triangles


def write_mesh(model, path: str, fmt: str) -> dict:
    """Write the hull in `fmt` (stl, ply or obj) to `path`; returns counts."""
    fmt = fmt.lower()
    if fmt not in FORMATS:
        raise CdprError(f"--format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    verts, tris = hull_mesh(model)
    name = model.robot.name
    if fmt == "stl":
        corners = verts[tris]
        normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        lengths = np.linalg.norm(normals, axis=1)
        normals = normals / np.where(lengths > 0, lengths, 1.0)[:, None]
        record = np.zeros(len(tris), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]))
        record["n"] = normals
        record["v"] = corners
        with open(path, "wb") as fh:
            fh.write(f"cdpr_workspace hull of {name}".encode()[:80].ljust(80, b" "))
            fh.write(struct.pack("<I", len(tris)))
            fh.write(record.tobytes())
    elif fmt == "ply":
        with open(path, "w", encoding="ascii") as fh:
            fh.write("ply\nformat ascii 1.0\n")
            fh.write(f"comment cdpr_workspace hull of {name}, metres\n")
            fh.write(f"element vertex {len(verts)}\nproperty double x\nproperty double y\nproperty double z\n")
            fh.write(f"element face {len(tris)}\nproperty list uchar int vertex_indices\nend_header\n")
            np.savetxt(fh, verts, fmt="%.9g")
            np.savetxt(fh, np.column_stack([np.full(len(tris), 3), tris]), fmt="%d")
    else:
        with open(path, "w", encoding="ascii") as fh:
            fh.write(f"# cdpr_workspace hull of {name}, metres\no {name}_workspace\n")
            np.savetxt(fh, verts, fmt="v %.9g %.9g %.9g")
            np.savetxt(fh, tris + 1, fmt="f %d %d %d")
    return {"path": path, "format": fmt, "vertices": int(len(verts)), "triangles": int(len(tris)),
            "volume_polyhedron": model.hull.volume_polyhedron}
