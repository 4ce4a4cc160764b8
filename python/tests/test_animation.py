"""Animated scenes from Python: glint.render(time=), glint.frames and scene.animation give
what `glint render --time`, `glint render --frames` and `glint info` give, through the same
glint-io code (SceneFile::at_time, frame_rate, frame_time)."""

import json
import os
import math
import subprocess

import numpy as np
import pytest

import glint
from test_cli_parity import SCENES, cli_render, exposure_of, glint_bin

ANIMATED = SCENES / "animated.toml"
# Small and quick, but the path tracer with several samples: every moving part shows.
SETTINGS = {"integrator": "path", "spp": 2, "width": 48}
CLI_SETTINGS = ["--integrator", "path", "--spp", "2", "--width", "48"]


def bits(image):
    return image.view(np.uint32)


@pytest.fixture(scope="module")
def animated():
    return glint.load(ANIMATED)


@pytest.mark.parametrize("time", [0.5, 1.25])
def test_render_at_a_time_is_the_clis_bit_for_bit(tmp_path, animated, time):
    cli = cli_render(ANIMATED, tmp_path / "cli.exr", *CLI_SETTINGS, "--time", str(time))
    py = glint.render(animated, time=time, progress=False, **SETTINGS) * exposure_of(animated)
    assert py.shape == cli.shape and py.mean() > 1e-3
    np.testing.assert_array_equal(bits(py), bits(cli))


def test_the_time_parity_has_teeth(tmp_path, animated):
    # The CLI at another time, or Python without a time, is another image.
    cli = cli_render(ANIMATED, tmp_path / "cli.exr", *CLI_SETTINGS, "--time", "0.5")
    for kw in ({"time": 1.25}, {}):
        py = glint.render(animated, progress=False, **SETTINGS, **kw) * exposure_of(animated)
        assert not np.array_equal(py, cli), kw


def test_time_changes_an_animated_scene_and_not_a_still_one(animated, small_scene):
    a0 = glint.render(animated, time=0.0, progress=False, **SETTINGS)
    assert not np.array_equal(glint.render(animated, time=1.0, progress=False, **SETTINGS), a0)
    # None is the time the file was loaded at (0), and rendering at other times in between
    # leaves the scene as it was.
    np.testing.assert_array_equal(glint.render(animated, progress=False, **SETTINGS), a0)
    cornell = glint.load(SCENES / "cornell.toml")
    for still in (cornell, small_scene):
        base = glint.render(still, progress=False, **SETTINGS)
        for t in (1.0, -3.0, 1e6):
            np.testing.assert_array_equal(glint.render(still, time=t, progress=False, **SETTINGS), base)


def test_frames_are_renders_at_n_over_fps(animated):
    fps = animated.animation["fps"]
    assert fps == 24.0
    got = list(glint.frames(animated, range(3, 5), progress=False, **SETTINGS))
    assert [n for n, _ in got] == [3, 4]
    for n, image in got:
        np.testing.assert_array_equal(bits(image), bits(glint.render(animated, time=n / fps, progress=False, **SETTINGS)))
    assert not np.array_equal(got[0][1], got[1][1])
    # An fps of one's own: frame 5 at 10 fps is at 0.5 s.
    ((n, image),) = glint.frames(animated, [5], fps=10, progress=False, **SETTINGS)
    assert n == 5
    np.testing.assert_array_equal(bits(image), bits(glint.render(animated, time=0.5, progress=False, **SETTINGS)))
    # numpy's whole numbers are frame numbers.
    assert [n for n, _ in glint.frames(animated, np.arange(1, 2), progress=False, **SETTINGS)] == [1]


def test_frames_are_the_clis_frames(tmp_path, animated):
    pattern = tmp_path / "f_####.exr"
    r = subprocess.run([str(glint_bin()), "render", str(ANIMATED), "--frames", "1-2", "--fps", "7", "-o",
                        str(pattern), "--quiet", *CLI_SETTINGS], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    for n, image in glint.frames(animated, range(1, 3), fps=7, progress=False, **SETTINGS):
        cli = glint.read_image(tmp_path / f"f_{n:04d}.exr")
        np.testing.assert_array_equal(bits(image * exposure_of(animated)), bits(cli))


def test_frames_of_a_still_scene_are_all_the_same(small_scene):
    images = [image for _, image in glint.frames(small_scene, range(0, 2), progress=False, **SETTINGS)]
    np.testing.assert_array_equal(images[0], images[1])


def test_animation_matches_glint_info(animated):
    r = subprocess.run([str(glint_bin()), "info", str(ANIMATED), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)["animation"]
    assert animated.animation == info
    assert animated.animation["animated"] > 0 and animated.animation["end"] > animated.animation["start"]
    assert glint.load(SCENES / "cornell.toml").animation is None
    assert glint.Scene().animation is None


def test_bad_times_and_frame_rates_raise_value_errors(animated, small_scene):
    for scene in (animated, small_scene):
        for bad in (math.nan, math.inf, -math.inf, "soon", True):
            with pytest.raises(ValueError, match="time: expected a.* number of seconds"):
                glint.render(scene, time=bad, progress=False, **SETTINGS)
        for bad in (0, -24, math.nan, math.inf, "fast", True):
            with pytest.raises(ValueError, match="fps: expected a positive number of frames per second"):
                glint.frames(scene, range(2), fps=bad)
        for bad in (-1, 1.5, "one", 2**32):
            with pytest.raises(ValueError, match="frames: frame numbers"):
                glint.frames(scene, [0, bad])
    with pytest.raises(TypeError, match="not time"):
        glint.frames(animated, range(2), time=1.0)


def test_another_time_of_a_scene_changed_in_code_is_refused():
    scene = glint.load(ANIMATED)
    scene.add_sphere((0, 3, 0), 0.2)
    # Its own time is the scene as it now is; another would lose the sphere.
    assert glint.render(scene, time=0.0, progress=False, **SETTINGS).shape == (27, 48, 3)
    with pytest.raises(ValueError, match="changed in code after it was loaded"):
        glint.render(scene, time=1.0, progress=False, **SETTINGS)


def test_a_camera_of_ones_own_stays_and_the_files_moves(animated):
    # Depth of the bottom rows: the floor in front of the camera, where nothing moves; it
    # changes only if the camera does.
    def floor(scene, t, **kw):
        return glint.render(scene, time=t, spp=1, integrator="depth", progress=False, **kw)[-2:]

    scene = glint.load(ANIMATED)
    scene.set_camera((0, 2.5, 7), (0, 0.6, 0), width=48, height=27)
    np.testing.assert_array_equal(floor(scene, 0.0), floor(scene, 2.0))
    assert not np.array_equal(floor(animated, 0.0, width=48), floor(animated, 2.0, width=48))
    # select_camera's choice is one of the file's: it moves with the file again.
    scene.select_camera(0)
    assert not np.array_equal(floor(scene, 0.0, width=48), floor(scene, 2.0, width=48))


def test_checkpoints_know_the_time(tmp_path, animated):
    ck = tmp_path / "t.ckpt"
    glint.render(animated, time=1.0, checkpoint=ck, progress=False, **SETTINGS)
    resumed = cli_render(ANIMATED, tmp_path / "r.exr", "--integrator", "path", "--spp", "4", "--width", "48",
                         "--time", "1.0", "--resume", str(ck))
    direct = glint.render(animated, time=1.0, progress=False, integrator="path", spp=4, width=48)
    np.testing.assert_array_equal(resumed, direct * exposure_of(animated))
    with pytest.raises(RuntimeError, match="t.ckpt"):
        glint.render(animated, time=1.5, resume=ck, progress=False, integrator="path", spp=4, width=48)


def test_a_dict_scene_animates_too():
    scene = glint.load_dict({
        "camera": {"eye": [0, 1, 5], "look_at": [0, 0.5, 0]},
        "render": {"width": 32, "height": 24},
        "materials": {"grey": {"type": "diffuse", "albedo": 0.6}},
        "shapes": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "material": "grey"},
                   {"type": "sphere", "center": [0, 0.5, 0], "radius": 0.5, "material": "grey",
                    "animate": {"times": [0, 1], "translate": [[-1, 0, 0], [1, 0, 0]]}}],
        "lights": [{"type": "point", "position": [0, 4, 2], "intensity": 30}],
    })
    assert scene.animation == {"start": 0.0, "end": 1.0, "fps": 24.0, "fps_from_file": False, "animated": 1,
                               "shutter": None}
    images = [glint.render(scene, time=t, spp=1, progress=False) for t in (0.0, 1.0, 0.0)]
    assert not np.array_equal(images[0], images[1])
    np.testing.assert_array_equal(images[0], images[2])


def test_motion_blur_is_the_clis_bit_for_bit(tmp_path, animated):
    cli = cli_render(ANIMATED, tmp_path / "cli.exr", *CLI_SETTINGS, "--time", "1", "--shutter", "0,0.25")
    py = glint.render(animated, time=1.0, shutter=(0, 0.25), progress=False, **SETTINGS) * exposure_of(animated)
    np.testing.assert_array_equal(bits(py), bits(cli))
    # And it is blurred: not the instant.
    still = glint.render(animated, time=1.0, progress=False, **SETTINGS) * exposure_of(animated)
    assert not np.array_equal(py, still)


def test_a_zero_shutter_is_the_instant(animated):
    a = glint.render(animated, time=1.0, shutter=(0.25, 0.25), progress=False, **SETTINGS)
    b = glint.render(animated, time=1.25, progress=False, **SETTINGS)
    np.testing.assert_array_equal(bits(a), bits(b))


def test_a_shutter_opening_at_the_loaded_time_blurs_the_loaded_scene(animated):
    # The shutter opens at the time the scene was loaded (0): the scene moving from there,
    # as glint render --shutter renders it (the loaded scene stays whole for that).
    a = glint.render(animated, shutter=(0, 0.25), progress=False, **SETTINGS)
    b = glint.render(animated, shutter=(0, 0.25), progress=False, **SETTINGS)
    np.testing.assert_array_equal(bits(a), bits(b))
    still = glint.render(animated, progress=False, **SETTINGS)
    assert np.isfinite(a).all() and a.mean() > 0.01
    assert not np.array_equal(bits(a), bits(still))


def test_bad_shutters_raise_value_errors(animated):
    for bad in [(1, 0), (0, float("nan")), "ab", (0,), 3]:
        with pytest.raises(ValueError, match="shutter"):
            glint.render(animated, shutter=bad, progress=False, **SETTINGS)


def test_frames_out_writes_the_clis_files_and_skips_finished_ones(tmp_path, animated):
    r = subprocess.run([str(glint_bin()), "render", str(ANIMATED), "--frames", "1-2", "--fps", "7", "-o",
                        str(tmp_path / "cli_##.exr"), "--quiet", *CLI_SETTINGS], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "py" / "f_##.exr"
    written = list(glint.frames(animated, [1, 2], fps=7, out=out, progress=False, **SETTINGS))
    assert [n for n, _ in written] == [1, 2]
    for n, path in written:
        assert path.endswith(f"f_0{n}.exr") and not (tmp_path / "py" / f"f_0{n}.exr.ckpt").exists()
        np.testing.assert_array_equal(bits(glint.read_image(path)), bits(glint.read_image(tmp_path / f"cli_0{n}.exr")))
    # A second run skips the finished frames: their files are left as they are.
    before = [os.stat(p).st_mtime_ns for _, p in written]
    again = list(glint.frames(animated, [1, 2], fps=7, out=out, progress=False, **SETTINGS))
    assert again == written and [os.stat(p).st_mtime_ns for _, p in written] == before


def test_frames_out_needs_a_frame_number_in_the_name(tmp_path, animated):
    with pytest.raises(ValueError, match="run of #"):
        glint.frames(animated, [0, 1], out=tmp_path / "f.exr", progress=False)
    # One frame may go to a plain name.
    [(n, path)] = glint.frames(animated, [0], out=tmp_path / "one.png", progress=False, spp=1, width=16)
    assert n == 0 and os.path.exists(path)
