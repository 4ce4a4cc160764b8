"""intersect's barycentrics and shading normals; ray arrays read in place."""

import tracemalloc

import numpy as np
import pytest

import glint


def triangle_scene(normals=None):
    s = glint.Scene()
    v = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0]], np.float32)
    s.add_mesh(v, [[0, 1, 2]], normals=normals)
    return s, v


def test_barycentrics_rebuild_the_hit_point():
    s, v = triangle_scene()
    rng = np.random.default_rng(1)
    xy = rng.uniform(0.05, 0.9, (200, 2)).astype(np.float32)
    xy = xy[xy.sum(1) < 1.8]
    o = np.column_stack([xy, np.full(len(xy), 3.0, np.float32)])
    d = np.tile(np.float32([0, 0, -1]), (len(xy), 1))
    h = s.intersect(o, d)
    assert h.hit.all()
    p = (1 - h.u - h.v)[:, None] * v[0] + h.u[:, None] * v[1] + h.v[:, None] * v[2]
    np.testing.assert_allclose(p, h.point, atol=1e-5)
    miss = s.intersect([[5, 5, 3]], [[0, 0, -1]])
    assert np.isnan(miss.u[0]) and np.isnan(miss.shading_normal[0]).all()


def test_shading_normal_interpolates_vertex_normals():
    n = np.array([[0, 0, 1], [1, 0, 1], [0, 0, 1]], np.float32)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    s, _ = triangle_scene(normals=n)
    h = s.intersect([[1.9, 0.05, 3], [0.05, 0.05, 3]], [[0, 0, -1], [0, 0, -1]])
    np.testing.assert_allclose(h.normal, [[0, 0, 1], [0, 0, 1]], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(h.shading_normal, axis=1), 1, atol=1e-5)
    assert h.shading_normal[0, 0] > 0.5 and abs(h.shading_normal[1, 0]) < 0.1


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_ray_arrays_are_not_copied(dtype):
    s = glint.Scene()
    s.add_sphere((0, 0, -5), 1.0)
    n = 400_000
    o = np.zeros((n, 3), dtype)
    d = np.zeros((n, 3), dtype)
    d[:, 2] = -1
    s.occluded(o[:1], d[:1])  # builds the BVH first
    tracemalloc.start()
    blocked = s.occluded(o, d)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert blocked.all()
    # A float32 copy of either array would be n * 12 bytes.
    assert peak < n * 6, f"{peak} bytes allocated through numpy: the rays were copied"
    h = s.intersect(o, d)
    assert np.allclose(h.t, 4.0)


def test_quad_hits_give_edge_coordinates():
    s = glint.Scene()
    corner, u, v = np.float32([-1, -1, 0]), np.float32([4, 0, 0]), np.float32([0, 2, 0])
    s.add_quad(corner, u, v)
    h = s.intersect([[0.0, 0.5, 3.0]], [[0, 0, -1]])
    np.testing.assert_allclose(corner + h.u[0] * u + h.v[0] * v, h.point[0], atol=1e-6)
    np.testing.assert_allclose([h.u[0], h.v[0]], [0.25, 0.75], atol=1e-6)
