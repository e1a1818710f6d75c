import struct

import numpy as np

from seiko_drake.meshes import read_stl, stl_to_cached_obj, triangles_to_obj

TET = np.array([
    [[0, 0, 0], [0, 1, 0], [1, 0, 0]],
    [[0, 0, 0], [1, 0, 0], [0, 0, 1]],
    [[0, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
], dtype=float)


def _binary_stl(tris):
    data = b"\0" * 80 + struct.pack("<I", len(tris))
    for t in tris:
        data += struct.pack("<3f", 0, 0, 0) + struct.pack("<9f", *t.ravel()) + b"\0\0"
    return data


def _ascii_stl(tris):
    lines = ["solid t"]
    for t in tris:
        lines += ["facet normal 0 0 0", "outer loop"]
        lines += [f"vertex {x} {y} {z}" for x, y, z in t]
        lines += ["endloop", "endfacet"]
    return "\n".join(lines + ["endsolid t"])


def test_read_binary_and_ascii(tmp_path):
    (tmp_path / "b.stl").write_bytes(_binary_stl(TET))
    (tmp_path / "a.stl").write_text(_ascii_stl(TET))
    np.testing.assert_allclose(read_stl(tmp_path / "b.stl"), TET)
    np.testing.assert_allclose(read_stl(tmp_path / "a.stl"), TET)


def _parse_obj(text):
    v = np.array([list(map(float, l.split()[1:])) for l in text.splitlines()
                  if l.startswith("v ")])
    f = np.array([list(map(int, l.split()[1:])) for l in text.splitlines()
                  if l.startswith("f ")]) - 1
    return v, f


def _signed_volume(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0


def test_obj_welds_vertices_and_keeps_orientation_when_mirrored():
    v, f = _parse_obj(triangles_to_obj(TET))
    assert len(v) == 4 and len(f) == 4
    vol = _signed_volume(v, f)
    assert abs(vol) == np.float64(abs(vol)) and abs(abs(vol) - 1 / 6) < 1e-9
    vm, fm = _parse_obj(triangles_to_obj(TET, scale=(1, -1, 1)))
    assert np.all(vm[:, 1] <= 0)
    # Mirroring keeps outward normals: same sign of the enclosed volume.
    assert np.sign(_signed_volume(vm, fm)) == np.sign(vol)


def test_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SEIKO_DRAKE_CACHE", str(tmp_path / "cache"))
    (tmp_path / "b.stl").write_bytes(_binary_stl(TET))
    out = stl_to_cached_obj(tmp_path / "b.stl")
    assert out.is_file() and str(out).startswith(str(tmp_path / "cache"))
    mtime = out.stat().st_mtime_ns
    assert stl_to_cached_obj(tmp_path / "b.stl") == out and out.stat().st_mtime_ns == mtime
    assert stl_to_cached_obj(tmp_path / "b.stl", scale=(1, -1, 1)) != out
