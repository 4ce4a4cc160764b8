"""The textbook worked example through the Python API."""

import math

import numpy as np
import pytest

import glint


def unit_sphere_scene():
    s = glint.Scene()
    sid = s.add_sphere((3, 0, 0), 1.0, material=glint.diffuse(0.8))
    return s, sid


def test_hit_on_the_unit_sphere():
    s, sid = unit_sphere_scene()
    assert sid == 0
    hits = s.intersect(np.array([[0.0, 0, 0]]), np.array([[1.0, 0, 0]]))
    assert hits.t.dtype == np.float32
    assert hits.t[0] == 2.0
    np.testing.assert_allclose(hits.point[0], (2, 0, 0), atol=1e-6)
    np.testing.assert_allclose(hits.normal[0], (-1, 0, 0), atol=1e-6)
    assert hits.instance_id[0] == 0
    assert hits.prim_id[0] == 0
    assert hits.hit.tolist() == [True]


def test_miss_gives_inf_and_minus_one():
    s, _ = unit_sphere_scene()
    hits = s.intersect([[0.0, 0, 0]], [[1.0, 2.0, 0]])
    assert math.isinf(hits.t[0]) and hits.t[0] > 0
    assert hits.prim_id[0] == -1
    assert hits.instance_id[0] == -1
    assert hits.instance_id.dtype == np.int64 and hits.prim_id.dtype == np.int64
    assert not hits.hit[0]


def test_both_rays_at_once_and_lengths():
    s, _ = unit_sphere_scene()
    hits = s.intersect(np.zeros((2, 3)), np.array([[1.0, 0, 0], [1.0, 2.0, 0]]))
    assert len(hits) == 2
    assert hits.t.shape == (2,) and hits.point.shape == (2, 3) and hits.normal.shape == (2, 3)
    assert hits.t[0] == 2.0 and math.isinf(hits.t[1])
    assert hits.instance_id.tolist() == [0, -1]


def test_t_is_in_units_of_the_direction_and_t_max_limits():
    s, _ = unit_sphere_scene()
    hits = s.intersect([[0.0, 0, 0]], [[2.0, 0, 0]])
    assert hits.t[0] == pytest.approx(1.0)
    assert s.intersect([[0.0, 0, 0]], [[1.0, 0, 0]], t_max=1.5).instance_id[0] == -1
    # Per-ray t_max.
    h = s.intersect(np.zeros((2, 3)), [[1.0, 0, 0]] * 2, t_max=np.array([1.5, 3.0]))
    assert h.instance_id.tolist() == [-1, 0]


def test_occluded():
    s, _ = unit_sphere_scene()
    o = np.zeros((3, 3))
    d = np.array([[1.0, 0, 0], [1.0, 2.0, 0], [1.0, 0, 0]])
    blocked = s.occluded(o, d, t_max=np.array([10.0, 10.0, 1.0]))
    assert blocked.dtype == np.bool_
    assert blocked.tolist() == [True, False, False]


def test_trimesh_keyword_names():
    s, _ = unit_sphere_scene()
    hits = s.intersect(ray_origins=[[0.0, 0, 0]], ray_directions=[[1.0, 0, 0]])
    assert hits.t[0] == 2.0


def test_mesh_prim_id_is_the_triangle_row():
    s = glint.Scene()
    s.add_sphere((0, 0, -50), 1.0)  # object 0
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=np.float64)
    idx = np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int32)
    mid = s.add_mesh(v, idx, material="py:0")
    assert mid == 1
    hits = s.intersect([[0.75, 0.25, 1.0], [0.25, 0.75, 1.0], [5, 5, 1]], [[0, 0, -1.0]] * 3)
    assert hits.instance_id.tolist() == [1, 1, -1]
    assert hits.prim_id.tolist() == [0, 1, -1]
    np.testing.assert_allclose(hits.t[:2], [1.0, 1.0])
    np.testing.assert_allclose(np.abs(hits.normal[:2]), [[0, 0, 1], [0, 0, 1]], atol=1e-6)


def test_the_bvh_is_rebuilt_after_changes():
    s, _ = unit_sphere_scene()
    assert s.intersect([[0.0, 0, 0]], [[1.0, 0, 0]]).instance_id[0] == 0
    nid = s.add_sphere((1.5, 0, 0), 0.25)
    hits = s.intersect([[0.0, 0, 0]], [[1.0, 0, 0]])
    assert hits.instance_id[0] == nid
    assert hits.t[0] == pytest.approx(1.25)


def test_loaded_worked_example(repo):
    s = glint.load(repo / "scenes" / "worked-example.toml")
    hits = s.intersect([[0.0, 0, 0]], [[1.0, 0, 0]])
    assert hits.t[0] == 2.0 and hits.instance_id[0] == 0
    assert s.object_names == ["unit sphere"]
    assert "white" in s.material_names
    # A material of the loaded file, by name.
    s.add_sphere((0, 0, 5), 1.0, material="white")
    with pytest.raises(ValueError, match="no material named 'nope'"):
        s.add_sphere((0, 0, 5), 1.0, material="nope")
