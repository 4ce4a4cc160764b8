"""numpy in: dtypes, layouts and shapes; clear errors for wrong ones."""

import numpy as np
import pytest

import glint

from conftest import uv_sphere


@pytest.fixture
def scene():
    s = glint.Scene()
    s.add_sphere((3, 0, 0), 1.0)
    return s


def test_float64_float32_int_and_lists_agree(scene):
    o64 = np.zeros((4, 3), dtype=np.float64)
    d64 = np.tile([1.0, 0.0, 0.0], (4, 1))
    ref = scene.intersect(o64.astype(np.float32), d64.astype(np.float32))
    for o, d in [(o64, d64), (o64.tolist(), d64.tolist()), (o64.astype(np.int32), d64.astype(np.int64))]:
        h = scene.intersect(o, d)
        np.testing.assert_array_equal(h.t, ref.t)
        np.testing.assert_array_equal(h.instance_id, ref.instance_id)


def test_non_contiguous_inputs(scene):
    big = np.zeros((8, 6))
    big[:, 3] = 1.0  # directions in columns 3..5
    o = big[::2, :3]  # strided rows and columns
    d = big[::2, 3:]
    assert not o.flags.c_contiguous
    h = scene.intersect(o, d)
    assert h.t.tolist() == [2.0] * 4
    f = np.asfortranarray(np.tile([1.0, 0, 0], (4, 1)))
    assert scene.intersect(np.zeros((4, 3)), f).t.tolist() == [2.0] * 4


def test_empty_ray_batch(scene):
    h = scene.intersect(np.zeros((0, 3)), np.zeros((0, 3)))
    assert len(h) == 0 and h.t.shape == (0,) and h.point.shape == (0, 3)


@pytest.mark.parametrize("shape", [(4, 2), (4,), (4, 3, 1), (3, 4)])
def test_wrong_shape_is_rejected_with_a_clear_message(scene, shape):
    with pytest.raises(ValueError) as e:
        scene.intersect(np.zeros(shape), np.zeros((4, 3)))
    msg = str(e.value)
    assert "origins" in msg and "(N, 3)" in msg and str(tuple(shape)).replace(",)", ",)") in msg


def test_mismatched_counts(scene):
    with pytest.raises(ValueError, match="same number of rows"):
        scene.intersect(np.zeros((4, 3)), np.zeros((5, 3)))


def test_wrong_dtype_is_a_type_error(scene):
    with pytest.raises(TypeError, match="directions must be a real-valued array"):
        scene.intersect(np.zeros((2, 3)), np.array([["a", "b", "c"]] * 2))
    with pytest.raises(TypeError, match="complex"):
        scene.intersect(np.zeros((2, 3), dtype=complex), np.zeros((2, 3)))


def test_add_mesh_checks_its_arrays():
    v, idx = uv_sphere(rings=4, segments=8)
    s = glint.Scene()
    with pytest.raises(ValueError, match=r"vertices must have shape \(N, 3\), got shape \(\d+, 2\)"):
        s.add_mesh(v[:, :2], idx)
    with pytest.raises(TypeError, match="indices must be an integer array"):
        s.add_mesh(v, idx.astype(np.float64))
    with pytest.raises(ValueError, match=r"indices must have shape \(M, 3\)"):
        s.add_mesh(v, idx[:, :2])
    bad = idx.copy()
    bad[2, 1] = len(v)
    with pytest.raises(ValueError, match=r"indices\[2, 1\] = \d+ is out of range"):
        s.add_mesh(v, bad)
    with pytest.raises(ValueError, match="normals must have shape"):
        s.add_mesh(v, idx, normals=v[:-1])
    # float32, float64, uint32 and non-contiguous inputs are accepted.
    s.add_mesh(v.astype(np.float32), idx.astype(np.uint32))
    s.add_mesh(np.asfortranarray(v), idx[:, :].T.copy().T, normals=v)
    assert s.object_count == 2


def test_degenerate_triangles_warn():
    s = glint.Scene()
    v = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0]], dtype=float)
    with pytest.warns(UserWarning, match="skipped 1 of 2 triangles"):
        s.add_mesh(v, [[0, 1, 2], [0, 1, 3]])


def test_vectors_and_colours_are_checked():
    s = glint.Scene()
    with pytest.raises(ValueError, match="center must be 3 numbers"):
        s.add_sphere((1, 2), 1.0)
    with pytest.raises(ValueError, match="radius must be a positive"):
        s.add_sphere((1, 2, 3), -1.0)
    with pytest.raises(ValueError, match="color must be finite and non-negative"):
        glint.diffuse((1, -1, 0))
    with pytest.raises(TypeError, match="material must be a glint.Material"):
        s.add_sphere((1, 2, 3), 1.0, material=42)
    assert glint.diffuse(0.5) == glint.diffuse((0.5, 0.5, 0.5))
    assert glint.glass(1.33).kind == "glass"
