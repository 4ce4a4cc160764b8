"""Python renders through the CLI's code path: the same scene and settings give the very
floats `glint render -o out.exr` writes, for every integrator and every file format."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

import glint

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENES = REPO / "scenes"


def glint_bin() -> pathlib.Path:
    """The CLI that python/test.sh built (GLINT_BIN), else the workspace's debug build."""
    p = pathlib.Path(os.environ.get("GLINT_BIN", REPO / "target" / "debug" / "glint"))
    if not p.is_file():
        pytest.fail(f"the glint binary {p} is missing: python/test.sh builds it (cargo build -p glint-cli)")
    return p


def cli_render(scene, out, *args):
    cmd = [str(glint_bin()), "render", str(scene), "-o", str(out), "--quiet", *args]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return glint.read_image(out)


def cli_args(settings):
    args = []
    for k, v in settings.items():
        args += ["--" + k.replace("_", "-"), str(v)]
    return args


def exposure_of(scene):
    return 2.0 ** scene.render_settings["exposure"]


@pytest.mark.parametrize(
    "settings",
    [
        {"integrator": "path", "spp": 4, "seed": 3, "width": 40},
        {"integrator": "path", "spp": 8, "max_depth": 3, "sampler": "independent", "filter": "gaussian",
         "clamp": 2.0, "width": 32, "height": 20},
        {"integrator": "path", "spp": 32, "noise_threshold": 0.05, "min_spp": 4, "width": 24},
        {"integrator": "whitted", "spp": 2, "width": 36},
        {"integrator": "normals", "spp": 1, "width": 30},
        {"integrator": "depth", "spp": 1, "width": 30},
        {"integrator": "path", "spp": 2, "aperture": 0.2, "focus_distance": 5.0, "light_samples": 2,
         "ray_epsilon": 0.001, "width": 30},
    ],
)
def test_bit_for_bit_with_the_cli(tmp_path, settings):
    path = SCENES / "cornell.toml"
    cli = cli_render(path, tmp_path / "cli.exr", *cli_args(settings), "--threads", "2")
    scene = glint.load(path)
    py = glint.render(scene, progress=False, **settings) * exposure_of(scene)
    assert py.shape == cli.shape and py.dtype == np.float32
    assert np.isfinite(py).all() and py.max() > 0
    # Same floats, bit for bit.
    np.testing.assert_array_equal(py.view(np.uint32), cli.view(np.uint32))


@pytest.mark.parametrize("name", ["cornell.toml", "cornell.pbrt", "cbox-spheres.xml", "assets/gem.ply",
                                  "envmap-mesh.toml", "instancing.toml", "materials.toml"])
def test_every_format_loads_and_matches_the_cli(tmp_path, name):
    path = SCENES / name
    args = {"integrator": "path", "spp": 2, "width": 32}
    cli = cli_render(path, tmp_path / "cli.exr", *cli_args(args))
    scene = glint.load(path)
    py = glint.render(scene, progress=False, **args) * exposure_of(scene)
    np.testing.assert_array_equal(py, cli)
    assert py.mean() > 1e-3, "the render is black"


def test_aux_images_match_the_cli(tmp_path):
    path = SCENES / "cornell.toml"
    args = ["--integrator", "path", "--spp", "2", "--width", "24", "--aux"]
    cli_render(path, tmp_path / "c.exr", *args)
    r = glint.render(glint.load(path), integrator="path", spp=2, width=24, aux=True, progress=False)
    np.testing.assert_array_equal(r.albedo, glint.read_image(tmp_path / "c.albedo.exr"))
    np.testing.assert_array_equal(r.normal, glint.read_image(tmp_path / "c.normal.exr"))
    np.testing.assert_array_equal(r.depth, glint.read_image(tmp_path / "c.depth.exr")[..., 0])
    image, albedo, normal, depth = r
    assert image.shape == albedo.shape == normal.shape and depth.shape == image.shape[:2]
    assert r.stats["reason"] == "finished" and r.stats["spp_mean"] == 2.0


def test_checkpoint_from_python_resumes_in_the_cli(tmp_path):
    path = SCENES / "cornell.toml"
    ck = tmp_path / "state.ckpt"
    glint.render(glint.load(path), integrator="path", spp=2, width=24, checkpoint=ck, progress=False)
    assert ck.is_file()
    resumed = cli_render(path, tmp_path / "r.exr", "--integrator", "path", "--spp", "4", "--width", "24",
                         "--resume", str(ck))
    direct = glint.render(glint.load(path), integrator="path", spp=4, width=24, progress=False)
    np.testing.assert_array_equal(resumed, direct * exposure_of(glint.load(path)))
    again = glint.render(glint.load(path), integrator="path", spp=4, width=24, resume=ck, progress=False)
    np.testing.assert_array_equal(again, direct)
    with pytest.raises(RuntimeError, match="state.ckpt"):
        glint.render(glint.load(path), integrator="path", spp=4, seed=9, width=24, resume=ck, progress=False)


def test_time_limit_stops_early():
    scene = glint.load(SCENES / "cornell.toml")
    r = glint.render(scene, integrator="path", spp=100000, width=64, time_limit=0.3, aux=True, progress=False)
    assert r.stats["reason"] == "time_limit"
    assert 0 < r.stats["spp_mean"] < 100000 and r.stats["seconds"] < 5


def test_bad_settings_name_the_argument():
    scene = glint.load(SCENES / "cornell.toml")
    for kw, text in [({"spp": 0}, "spp"), ({"max_depth": 0}, "max_depth"), ({"time_limit": -1.0}, "time_limit"),
                     ({"noise_threshold": 0.0}, "noise_threshold"), ({"min_spp": 0}, "min_spp"),
                     ({"clamp": 0.0}, "clamp"), ({"sampler": "halton"}, "unknown sampler 'halton'"),
                     ({"filter": "lanczos"}, "unknown filter 'lanczos'"), ({"width": 0}, "size")]:
        with pytest.raises(ValueError, match=text):
            glint.render(scene, progress=False, **kw)


def test_settings_of_the_wrong_type_name_the_argument():
    scene = glint.load(SCENES / "cornell.toml")
    for kw, text in [({"spp": 1.5}, "spp: 1.5: expected a whole number"), ({"spp": -1}, "spp: -1: out of range"),
                     ({"integrator": 3}, "integrator: 3: expected a name"), ({"clamp": "x"}, "clamp: 'x': expected a number")]:
        with pytest.raises(ValueError, match=text):
            glint.render(scene, progress=False, **kw)
    # numpy's whole numbers are whole numbers.
    assert glint.render(scene, spp=np.int64(1), width=np.int32(8), progress=False).shape[1] == 8


def test_camera_matches_the_clis(tmp_path):
    from test_cameras import TWO_SENSORS

    path = tmp_path / "two.xml"
    path.write_text(TWO_SENSORS)
    cli = cli_render(path, tmp_path / "top.exr", "--camera", "top", "--spp", "2")
    scene = glint.load(path)
    py = glint.render(scene, camera="top", spp=2, progress=False) * exposure_of(scene)
    np.testing.assert_array_equal(py, cli)


def test_checkpoints_of_scenes_built_in_code(small_scene, tmp_path):
    ck = tmp_path / "built.ckpt"
    glint.render(small_scene, integrator="path", spp=2, checkpoint=ck, progress=False)
    resumed = glint.render(small_scene, integrator="path", spp=4, resume=ck, progress=False)
    np.testing.assert_array_equal(resumed, glint.render(small_scene, integrator="path", spp=4, progress=False))
    small_scene.add_sphere((0, 3, 0), 0.2)  # another scene now: the checkpoint does not fit
    with pytest.raises(RuntimeError, match="built.ckpt"):
        glint.render(small_scene, integrator="path", spp=4, resume=ck, progress=False)


def test_the_comparison_has_teeth(tmp_path):
    # A negative control: another seed, or one more bounce, changes the floats.
    path = SCENES / "cornell.toml"
    cli = cli_render(path, tmp_path / "cli.exr", "--integrator", "path", "--spp", "2", "--width", "24")
    scene = glint.load(path)
    same = glint.render(scene, integrator="path", spp=2, width=24, progress=False) * exposure_of(scene)
    np.testing.assert_array_equal(same, cli)
    for other in ({"seed": 1}, {"max_depth": 2}):
        img = glint.render(scene, integrator="path", spp=2, width=24, progress=False, **other) * exposure_of(scene)
        assert not np.array_equal(img, cli), other
