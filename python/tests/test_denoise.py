"""glint.denoise and glint.render(..., denoise=True): Open Image Denoise through the CLI's
code path. On numpy arrays it gives the floats `glint render --denoise` writes; a missing
library says how to get it. Tests that need OIDN skip without it (./test.sh installs it)."""

import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import glint
from test_cli_parity import cli_render

SCENE = pathlib.Path(__file__).resolve().parents[2] / "scenes" / "cornell.toml"
SMALL = ["--integrator", "path", "--spp", "4", "--width", "40", "--height", "40", "--light-samples", "1"]


@pytest.fixture
def oidn():
    """Skips without the OIDN library, unless GLINT_OIDN_LIB is set (then it must load)."""
    try:
        glint.denoise(np.zeros((2, 2, 3), np.float32))
    except RuntimeError as e:
        if os.environ.get("GLINT_OIDN_LIB"):
            pytest.fail(f"GLINT_OIDN_LIB is set but OIDN does not load: {e}")
        pytest.skip("needs Open Image Denoise (./test.sh installs it; or set GLINT_OIDN_LIB)")


def test_denoise_on_arrays_matches_the_cli(tmp_path, oidn):
    out = tmp_path / "x.pfm"
    denoised = cli_render(SCENE, out, *SMALL, "--denoise", "--keep-noisy", "--aux")
    noisy, albedo, normal = (glint.read_image(tmp_path / f"x.{n}.pfm") for n in ("noisy", "albedo", "normal"))
    ours = glint.denoise(noisy, albedo, normal)
    assert ours.dtype == np.float32 and ours.shape == noisy.shape
    np.testing.assert_array_equal(ours, denoised)
    assert np.isfinite(ours).all()
    assert not np.array_equal(ours, noisy)


def test_render_with_denoise_matches_the_cli(tmp_path, oidn):
    cli = cli_render(SCENE, tmp_path / "x.pfm", *SMALL, "--denoise")
    scene = glint.load(SCENE)
    r = glint.render(scene, integrator="path", spp=4, width=40, height=40, light_samples=1,
                     denoise=True, aux=True, progress=False)
    np.testing.assert_array_equal(r.image, cli)
    plain = glint.render(scene, integrator="path", spp=4, width=40, height=40, light_samples=1, progress=False)
    np.testing.assert_array_equal(r.noisy, plain)


def test_colour_only_and_guided_denoising_differ(oidn):
    rng = np.random.default_rng(1)
    color = (rng.random((24, 32, 3)) < 0.25).astype(np.float32) * 2.0
    albedo = np.full_like(color, 0.5)
    albedo[:, 16:] = 0.9
    alone = glint.denoise(color)
    guided = glint.denoise(color, albedo)
    assert np.isfinite(alone).all() and np.isfinite(guided).all()
    assert not np.array_equal(alone, guided)


def test_bad_arrays_are_value_errors():
    color = np.zeros((4, 5, 3), np.float32)
    with pytest.raises(ValueError, match="the albedo image is 4x4 but the color image is 4x5"):
        glint.denoise(color, np.zeros((4, 4, 3)))
    with pytest.raises(ValueError, match="shape"):
        glint.denoise(np.zeros((4, 5)))


def test_a_window_is_not_denoised_alone():
    scene = glint.load(SCENE)
    with pytest.raises(ValueError, match="denoise the assembled image"):
        glint.render(scene, spp=1, width=8, height=8, window=(0, 0, 4, 4), denoise=True, progress=False)


def test_a_missing_library_says_how_to_get_it():
    code = "import glint, numpy as np; glint.denoise(np.zeros((2, 2, 3), np.float32))"
    env = dict(os.environ, GLINT_OIDN_LIB="/nonexistent/oidn")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert r.returncode != 0
    assert "RuntimeError: Open Image Denoise (OIDN) 1.x was not found" in r.stderr, r.stderr
    assert "GLINT_OIDN_LIB=/nonexistent/oidn: no such file or folder" in r.stderr
    assert "pip install oidn" in r.stderr
