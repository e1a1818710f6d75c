"""STL -> OBJ conversion into a user cache folder.

Drake's Meshcat path does not show ``.stl`` visuals and its proximity engine cannot read
them, so a robot's STL meshes (e.g. from the installed example-robot-data package) are
converted on first use. The converted files stay on the user's machine only: meshes under
licences such as CC BY-NC-ND are never committed to this repository.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from seiko_drake.errors import ModelError


def cache_dir() -> Path:
    """``$SEIKO_DRAKE_CACHE`` or ``$XDG_CACHE_HOME/seiko-drake`` or ``~/.cache/seiko-drake``."""
    env = os.environ.get("SEIKO_DRAKE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "seiko-drake"


def read_stl(path: str | Path) -> np.ndarray:
    """Returns the triangles of a binary or ASCII STL file as an (N, 3, 3) array."""
    data = Path(path).read_bytes()
    if len(data) >= 84:
        n = int.from_bytes(data[80:84], "little")
        if 84 + 50 * n == len(data):
            rec = np.dtype([("normal", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
            return np.frombuffer(data, dtype=rec, count=n, offset=84)["v"].astype(float)
    text = data.decode("ascii", errors="replace")
    if not text.lstrip().startswith("solid"):
        raise ModelError(f"not an STL file: {str(path)!r}")
    verts = [list(map(float, line.split()[1:4]))
             for line in text.splitlines() if line.strip().startswith("vertex")]
    if len(verts) % 3:
        raise ModelError(f"malformed ASCII STL: {str(path)!r}")
    return np.asarray(verts, dtype=float).reshape(-1, 3, 3)


def triangles_to_obj(tris: np.ndarray, scale=(1.0, 1.0, 1.0)) -> str:
    """Welds duplicate vertices and writes Wavefront OBJ text (1-based faces).

    A scale with a negative determinant (a mirrored mesh) flips the face winding so the
    normals still point outwards.
    """
    scale = np.asarray(scale, dtype=float)
    tris = tris * scale
    if np.prod(scale) < 0:
        tris = tris[:, ::-1, :]
    flat = np.round(tris.reshape(-1, 3), 7)
    uniq, inverse = np.unique(flat, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3) + 1
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
                  & (faces[:, 0] != faces[:, 2])]
    lines = ["# converted by seiko-drake"]
    lines += [f"v {x:.7g} {y:.7g} {z:.7g}" for x, y, z in uniq]
    lines += [f"f {a} {b} {c}" for a, b, c in faces]
    return "\n".join(lines) + "\n"


def stl_to_cached_obj(stl_path: str | Path, scale=(1.0, 1.0, 1.0)) -> Path:
    """Converts once and returns the cached OBJ path (keyed by file content and scale)."""
    stl_path = Path(stl_path)
    if not stl_path.is_file():
        raise ModelError(f"mesh file not found: {str(stl_path)!r}")
    key = hashlib.sha1(stl_path.read_bytes() + repr(tuple(scale)).encode()).hexdigest()[:16]
    out = cache_dir() / "meshes" / f"{stl_path.stem}_{key}.obj"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(triangles_to_obj(read_stl(stl_path), scale))
        tmp.replace(out)  # atomic: parallel workers may race on first use
    return out
