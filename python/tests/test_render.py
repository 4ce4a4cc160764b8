"""Rendering into numpy: shapes, dtypes, determinism, images."""

import numpy as np
import pytest

import glint


def test_shape_and_dtype(small_scene):
    img = glint.render(small_scene, spp=1)
    assert isinstance(img, np.ndarray)
    assert img.shape == (24, 40, 3) and img.dtype == np.float32
    assert img.flags.c_contiguous
    assert np.isfinite(img).all() and img.max() > 0


def test_width_and_height_overrides(small_scene):
    assert glint.render(small_scene, spp=1, width=20, height=10).shape == (10, 20, 3)
    # One side given: the camera's aspect ratio is kept.
    assert glint.render(small_scene, spp=1, width=20).shape == (12, 20, 3)
    assert small_scene.render(spp=1, height=6).shape == (6, 10, 3)


def test_same_seed_same_image_whatever_the_threads(small_scene):
    a = glint.render(small_scene, spp=4, seed=7, threads=1)
    b = glint.render(small_scene, spp=4, seed=7, threads=2)
    c = glint.render(small_scene, spp=4, seed=7)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, c)
    d = glint.render(small_scene, spp=4, seed=8, threads=1)
    assert not np.array_equal(a, d)  # soft shadows: the seed matters


def test_integrators(small_scene):
    n = glint.render(small_scene, spp=1, integrator="normals")
    assert n.min() >= 0 and n.max() <= 1
    depth = glint.render(small_scene, spp=1, integrator="depth", max_depth=1)
    assert depth.max() > 1  # distances in scene units
    with pytest.raises(ValueError, match="unknown integrator 'nope'"):
        glint.render(small_scene, integrator="nope")
    with pytest.raises(ValueError, match="spp: 0: expected at least 1"):
        glint.render(small_scene, spp=0)


def test_no_camera_is_an_error():
    s = glint.Scene()
    s.add_sphere((0, 0, 0), 1)
    with pytest.raises(ValueError, match="set_camera"):
        glint.render(s)
    assert s._repr_png_() is None


def test_progress_callback_reaches_the_last_sample(small_scene):
    seen = []
    glint.render(small_scene, spp=2, progress=lambda done, total: seen.append((done, total)))
    # (samples done, samples in all): 40 x 24 pixels x 2 spp.
    assert seen and seen[-1] == (1920, 1920)
    assert all(t == 1920 for _, t in seen)


def test_progress_callback_errors_propagate(small_scene):
    def boom(done, total):
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        glint.render(small_scene, spp=1, progress=boom)


def test_write_png_exr_and_image_display(small_scene, tmp_path):
    img = glint.render(small_scene, spp=1)
    glint.write_png(tmp_path / "a.png", img, tonemap="aces", exposure=0.5)
    assert (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    glint.write_exr(tmp_path / "a.exr", img)
    assert (tmp_path / "a.exr").read_bytes()[:4] == b"\x76\x2f\x31\x01"
    # float64 and non-contiguous images are accepted.
    glint.write_png(str(tmp_path / "b.png"), img.astype(np.float64)[:, ::2])
    with pytest.raises(ValueError, match=r"image must have shape \(H, W, 3\)"):
        glint.write_png(tmp_path / "c.png", img[:, :, :2])
    with pytest.raises(ValueError, match="unknown tone map"):
        glint.write_png(tmp_path / "c.png", img, tonemap="sepia")
    with pytest.raises(OSError, match="missing-dir"):
        glint.write_png(tmp_path / "missing-dir" / "c.png", img)
    png = glint.Image(img).\
        _repr_png_()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert small_scene._repr_png_()[:8] == b"\x89PNG\r\n\x1a\n"


def test_showcase_renders_small(repo):
    s = glint.load(repo / "scenes" / "showcase.toml")
    assert s.object_count > 3 and s.camera is not None
    img = glint.render(s, spp=1, width=48)
    cam = s.camera
    assert img.shape == (round(48 * cam["height"] / cam["width"]), 48, 3)
    assert img.dtype == np.float32 and np.isfinite(img).all() and img.mean() > 0.01
