"""glint.render(..., device="gpu"): glint-gpu's kernel through the function `glint render
--device gpu` calls. Against the CPU path tracer (a statistical test: the GPU's random numbers
differ), against the CLI's GPU render (bit for bit: same kernel, adapter and numbers), itself
(determinism), and its refusals, worded as the CLI words them.

The renders need a GPU adapter (on a machine without a GPU, Mesa's lavapipe:
`apt-get install mesa-vulkan-drivers`); without one they are skipped, saying so. The refusals
need none: they come before any adapter is looked for.
"""

import _thread
import pathlib
import subprocess
import threading
import time

import numpy as np
import pytest

import glint
from test_cli_parity import cli_render, exposure_of, glint_bin
from test_interrupt import default_sigint  # noqa: F401 (a fixture)

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENES = REPO / "scenes"


@pytest.fixture(scope="module")
def gpu():
    """Skips the test (with the reason) where wgpu finds no adapter; fails on any other error."""
    s = glint.Scene()
    s.add_sphere((0, 0, 0), 1.0, glint.diffuse(0.5))
    s.set_camera((0, 0, 4), (0, 0, 0), width=8, height=8)
    try:
        glint.render(s, integrator="path", spp=1, device="gpu", progress=False)
    except glint.GpuUnavailableError as e:
        if "no GPU adapter" in str(e):
            pytest.skip(f"no GPU adapter (install a Vulkan driver, or lavapipe: apt-get install mesa-vulkan-drivers): {e}")
        raise


def block_statistic(a, b, block=8):
    """The block statistic of crates/glint-gpu/tests/gpu.rs (the Mitsuba guard's): D = a - b per
    pixel and channel; per 8x8 block, t = mean(D) over its standard error from D's own spread.
    Returns q (the mean of t^2 over blocks and channels) and z per channel (the image mean of D
    over its standard error)."""
    d = (a.astype(np.float64) - b.astype(np.float64))
    h, w, _ = d.shape
    q, terms = 0.0, 0
    total = np.zeros(3)
    var = np.zeros(3)
    for y in range(0, h, block):
        for x in range(0, w, block):
            for c in range(3):
                v = d[y:y + block, x:x + block, c].ravel()
                n = v.size
                m = v.mean()
                s2 = ((v - m) ** 2).sum() / (n - 1) / n
                q += m * m / (s2 + 1e-12)
                terms += 1
                total[c] += m * n
                var[c] += s2 * n * n
    return q / terms, total / np.maximum(np.sqrt(var), 1e-12)


CORNELL = {"integrator": "path", "width": 64, "height": 64, "progress": False}


def test_the_gpu_agrees_with_the_cpu_within_noise(gpu):
    # 64x64 pixels, 32 spp each, 64 blocks x 3 channels: if both are unbiased estimates of the
    # same image, t is about Student-t with 63 degrees of freedom (E t^2 = 1.03; the mean of
    # 192 of them has a standard deviation of about 0.11), so q <= 1.5 is 4 of them; |z| <= 4.5
    # as in the Mitsuba guard. Different seeds: the two renders' noise is independent.
    scene = glint.load(SCENES / "cornell.toml")
    g = glint.render(scene, spp=32, seed=1, device="gpu", **CORNELL)
    c = glint.render(scene, spp=32, seed=2, device="cpu", **CORNELL)
    assert g.shape == c.shape == (64, 64, 3) and g.dtype == np.float32
    assert np.isfinite(g).all() and g.mean() > 0.05
    q, z = block_statistic(g, c)
    print(f"GPU vs CPU: q = {q:.3f}, z = {np.round(z, 2)}; means {g.mean(axis=(0, 1))} vs {c.mean(axis=(0, 1))}")
    assert q <= 1.5 and np.all(np.abs(z) <= 4.5), (q, z)
    # The test has power: 5% less light on the GPU's side fails it (z -5.3 to -8.1 over four
    # seed pairs; 3% is at the edge here, z -2.8 to -5.4: cornell.toml's glass ball is noisy).
    q2, z2 = block_statistic(g * 0.95, c)
    assert q2 > 1.5 or np.any(np.abs(z2) > 4.5), (q2, z2)


def test_the_same_seed_gives_the_same_image_and_frames_take_the_device(gpu):
    scene = glint.load(SCENES / "cornell.toml")
    args = dict(CORNELL, width=24, height=24, spp=4)
    a = glint.render(scene, seed=5, device="gpu", **args)
    b = glint.render(scene, seed=5, device="gpu", **args)
    np.testing.assert_array_equal(a.view(np.uint32), b.view(np.uint32))
    assert not np.array_equal(a, glint.render(scene, seed=6, device="gpu", **args))
    # glint.frames passes the device on: frame 0 of a still scene is that render.
    [(n, frame)] = list(glint.frames(scene, [0], seed=5, device="gpu", **args))
    assert n == 0
    np.testing.assert_array_equal(frame, a)


def test_frames_written_to_files_render_on_the_gpu(gpu, tmp_path):
    # glint.frames(out=...) keeps each frame's checkpoint beside it, which the GPU resumes.
    scene = glint.load(SCENES / "animated.toml")
    out = tmp_path / "f_##.exr"
    written = list(glint.frames(scene, [0, 1], out=out, device="gpu", spp=2, width=24, progress=False))
    assert [n for n, _ in written] == [0, 1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f_00.exr", "f_01.exr"]


@pytest.mark.parametrize("filt", ["box", "mitchell"])
def test_python_and_the_cli_render_the_same_floats_on_the_gpu(gpu, tmp_path, filt):
    # Mitchell: signed filter weights, from the table the kernel reads, in both front ends.
    path = SCENES / "cornell.toml"
    settings = {"integrator": "path", "spp": 3, "seed": 4, "width": 32, "height": 24, "filter": filt}
    args = [a for k, v in settings.items() for a in ("--" + k, str(v))]
    cli = cli_render(path, tmp_path / "cli.exr", *args, "--device", "gpu")
    scene = glint.load(path)
    py = glint.render(scene, progress=False, device="gpu", **settings) * exposure_of(scene)
    np.testing.assert_array_equal(py.view(np.uint32), cli.view(np.uint32))


def cli_error(*args):
    r = subprocess.run([str(glint_bin()), "render", *map(str, args), "--quiet", "-o", "x.png"],
                       capture_output=True, text=True)
    assert r.returncode != 0
    return r.stderr


def test_scene_features_are_refused_by_name_as_the_cli_says_it(tmp_path):
    # No adapter needed: glint-gpu refuses before it looks for one.
    animated = SCENES / "animated.toml"
    with pytest.raises(glint.GpuUnsupportedError) as e:
        glint.render(glint.load(animated), device="gpu", shutter=(0, 0.1), progress=False)
    assert "motion blur" in str(e.value)
    assert str(e.value) in cli_error(animated, "--device", "gpu", "--shutter", "0,0.1")
    # A ValueError too, as setting errors are.
    assert isinstance(e.value, ValueError)


@pytest.mark.parametrize("option, text", [
    ({"window": (0, 0, 4, 4)}, "window"),
])
def test_options_the_gpu_lacks_are_refused_by_name(option, text):
    scene = glint.load(SCENES / "cornell.toml")
    with pytest.raises(glint.GpuUnsupportedError, match=rf'device="gpu" does not support {text}') as e:
        glint.render(scene, integrator="path", spp=1, width=8, device="gpu", progress=False, **option)
    assert 'use device="cpu"' in str(e.value)


@pytest.mark.parametrize("device", ["cuda", "GPU", "", 1, True])
def test_bad_devices_name_the_allowed_ones(device):
    scene = glint.load(SCENES / "cornell.toml")
    with pytest.raises(ValueError, match=r'device: expected "cpu" or "gpu"'):
        glint.render(scene, device=device, progress=False)


def test_ctrl_c_stops_a_gpu_render_between_passes_and_progress_is_reported(gpu, default_sigint):  # noqa: F811
    # As on the CPU (test_interrupt.py): Ctrl-C raises RenderInterrupted with the passes
    # rendered so far; here the render stops after the pass it came in (a pass of 32x32
    # pixels takes milliseconds on lavapipe). Progress is reported after every pass.
    scene = glint.load(SCENES / "cornell.toml")
    sent, seen = [], []

    def interrupt():
        sent.append(time.monotonic())
        _thread.interrupt_main()

    spp, width = 1_000_000, 32
    threading.Timer(1.0, interrupt).start()
    with pytest.raises(KeyboardInterrupt) as e:
        glint.render(scene, integrator="path", spp=spp, width=width, device="gpu",
                     progress=lambda done, total: seen.append((done, total)))
    took = time.monotonic() - sent[0]
    assert took < 1.0, f"took {took:.2f} s to stop after Ctrl-C"
    assert isinstance(e.value, glint.RenderInterrupted)
    image = e.value.result
    assert image.shape == (width, width, 3) and np.isfinite(image).all() and image.max() > 0
    total = spp * width * width
    assert seen and all(t == total for _, t in seen)
    done = [d for d, _ in seen]
    assert done == sorted(done) and 0 < done[-1] < total and done[-1] % (width * width) == 0


@pytest.mark.parametrize("integrator", ["whitted", "normals", "depth"])
def test_the_classic_integrators_render_on_the_gpu_as_on_the_cpu(gpu, integrator):
    # The same camera samples and area-light samples as the CPU's (same seed): the same image
    # up to f32 rounding (crates/glint-gpu/tests/gpu.rs has the scenes and the controls).
    scene = glint.load(SCENES / "showcase.toml")
    args = dict(integrator=integrator, spp=2, seed=3, width=48, height=27, progress=False)
    g = glint.render(scene, device="gpu", **args)
    c = glint.render(scene, device="cpu", **args)
    same = np.abs(g - c).mean()
    assert same <= 1e-5 * max(1.0, float(np.abs(c).mean())), same
    # Another seed moves the camera samples: far more apart than that.
    other = np.abs(g - glint.render(scene, device="cpu", **dict(args, seed=4))).mean()
    assert other > 100 * same, (same, other)


def test_aux_images_of_a_gpu_render_are_the_cpus(gpu):
    # The first non-specular surface's albedo and normal, the first hit's distance: from the
    # CPU's random numbers, so with the same seed the CPU's images up to rounding.
    scene = glint.load(SCENES / "cornell.toml")
    args = dict(integrator="path", spp=3, seed=5, width=40, height=32, progress=False, aux=True)
    g = glint.render(scene, device="gpu", **args)
    c = glint.render(scene, device="cpu", **args)
    for name in ("albedo", "normal", "depth"):
        a, b = getattr(g, name), getattr(c, name)
        assert a.shape == b.shape and a.dtype == np.float32, name
        assert np.abs(b).mean() > 0.05, name
        assert np.abs(a - b).mean() <= 1e-4 * max(1.0, np.abs(b).mean()), name
    assert np.abs(g.albedo - g.image).mean() > 0.01
    assert g.stats["device"] == "gpu" and g.stats["spp"] == 3


def test_a_gpu_render_resumes_from_its_checkpoint_bit_for_bit(gpu, tmp_path):
    # As glint render --device gpu --checkpoint / --resume: 2 passes saved, resumed to 5, the
    # floats of 5 passes at once; the CPU refuses the GPU's checkpoint.
    scene = glint.load(SCENES / "cornell.toml")
    args = dict(integrator="path", seed=3, width=40, height=24, progress=False, device="gpu")
    ckpt = tmp_path / "c.ckpt"
    glint.render(scene, spp=2, checkpoint=ckpt, **args)
    assert ckpt.is_file()
    resumed = glint.render(scene, spp=5, resume=ckpt, **args)
    straight = glint.render(scene, spp=5, **args)
    np.testing.assert_array_equal(resumed.view(np.uint32), straight.view(np.uint32))
    with pytest.raises(Exception, match="device differ"):
        glint.render(scene, spp=5, resume=ckpt, **dict(args, device="cpu"))


def test_the_wavefront_kernel_renders_the_megakernels_floats(gpu):
    # gpu_kernel picks the driver, as `glint render --gpu-kernel` does; the two drivers run the
    # same stage functions, so the floats are the same bit for bit (docs/gpu.md).
    scene = glint.load(SCENES / "cornell.toml")
    args = dict(CORNELL, width=20, height=16, spp=2, seed=3)
    mega = glint.render(scene, device="gpu", **args)
    wave = glint.render(scene, device="gpu", gpu_kernel="wavefront", **args)
    np.testing.assert_array_equal(mega.view(np.uint32), wave.view(np.uint32))
    np.testing.assert_array_equal(mega, glint.render(scene, device="gpu", gpu_kernel="megakernel", **args))


def test_a_gpu_kernel_needs_the_gpu_and_a_known_name():
    # Checked before any adapter is looked for, so these run on every machine.
    scene = glint.load(SCENES / "cornell.toml")
    with pytest.raises(ValueError, match='add device="gpu"'):
        glint.render(scene, integrator="path", spp=1, width=8, height=8, progress=False, gpu_kernel="wavefront")
    with pytest.raises(ValueError, match="unknown GPU kernel 'warp'"):
        glint.render(scene, integrator="path", spp=1, width=8, height=8, progress=False, device="gpu",
                     gpu_kernel="warp")
