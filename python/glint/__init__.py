"""glint from Python: the glint ray tracer's Rust core, with numpy in and out.

    >>> import glint, numpy as np
    >>> scene = glint.Scene()
    >>> scene.add_sphere((3, 0, 0), 1.0, material=glint.diffuse((0.8, 0.2, 0.2)))
    0
    >>> hits = scene.intersect(np.zeros((1, 3)), np.array([[1.0, 0, 0]]))
    >>> float(hits.t[0])
    2.0

The native module ``glint._glint`` does the work (rendering, intersection, file I/O)
with the GIL released; this package re-exports it and adds small pure-Python helpers:
warnings, progress bars and rich display in Jupyter. See ``python/README.md``.
"""

from __future__ import annotations

import json
import math
import operator
import os
import sys
import tempfile
import warnings as _warnings
from typing import Any, Callable, Dict, Iterable, Iterator, List, Optional, Tuple, Union

import numpy as np

from . import _glint
from ._glint import (GpuUnavailableError, GpuUnsupportedError, Hits, Material, SceneError, __version__, diffuse,
                     emissive, glass, mirror, read_image)

__all__ = [
    "Scene",
    "Material",
    "Hits",
    "Image",
    "SceneError",
    "SceneWarning",
    "GpuUnsupportedError",
    "GpuUnavailableError",
    "RenderResult",
    "RenderInterrupted",
    "load",
    "load_dict",
    "convert",
    "material",
    "render",
    "denoise",
    "frames",
    "write_png",
    "write_exr",
    "write_image",
    "read_image",
    "diffuse",
    "mirror",
    "glass",
    "emissive",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


class SceneWarning(UserWarning):
    """A scene file loaded, but something in it is probably not what was meant."""


class RenderInterrupted(KeyboardInterrupt):
    """Ctrl-C stopped a render: ``.result`` holds what was rendered so far (the image, or a
    :class:`RenderResult` with ``aux=True``). A ``KeyboardInterrupt``, so that code that
    stops on Ctrl-C still stops."""

    def __init__(self, result: Any) -> None:
        super().__init__("render interrupted: .result holds the samples rendered so far")
        self.result = result


class RenderResult:
    """A render with its auxiliary images (``glint.render(..., aux=True)``).

    ``image`` (H, W, 3) linear RGB; ``albedo`` (H, W, 3) and ``normal`` (H, W, 3, unit
    vectors, world space) of the first surface each pixel sees, and ``depth`` (H, W), its
    distance along the ray: the inputs of denoisers, as ``glint render --aux`` writes them
    (albedo and normal are those of the first non-specular surface: seen through mirrors
    and smooth glass, as Open Image Denoise expects). With ``denoise=True``, ``image`` is
    denoised and ``noisy`` is the render as it is (else None).
    ``stats``: spp, spp_mean, reason ("finished", "time_limit", "cancelled"), rays,
    converged_pixels, non_finite_samples, seconds.
    """

    def __init__(self, d: Dict[str, Any]) -> None:
        self.image: np.ndarray = d.pop("image")
        self.albedo: Optional[np.ndarray] = d.pop("albedo", None)
        self.normal: Optional[np.ndarray] = d.pop("normal", None)
        self.depth: Optional[np.ndarray] = d.pop("depth", None)
        self.noisy: Optional[np.ndarray] = d.pop("noisy", None)
        self.stats: Dict[str, Any] = d

    def __iter__(self):
        return iter((self.image, self.albedo, self.normal, self.depth))

    def __repr__(self) -> str:
        h, w, _ = self.image.shape
        return f"<glint.RenderResult {w}x{h}, {self.stats.get('spp_mean', 0):.1f} spp, {self.stats.get('reason')}>"


class Scene(_glint.Scene):
    """A scene: objects, materials, lights, a sky and (optionally) a camera.

    Build one in code (``Scene()``, then ``add_*``) or load a glint TOML file with
    :func:`glint.load`. In Jupyter a scene with a camera displays as a small preview render.
    """

    def intersect(self, origins: Any = None, directions: Any = None, t_max: Any = math.inf, t_min: float = 0.0,
                  **aliases: Any) -> Hits:
        """Nearest hits of N rays (see the stub for the full description).

        ``ray_origins``/``ray_directions`` are accepted as aliases of ``origins`` and
        ``directions`` (trimesh's names).
        """
        return super().intersect(*_ray_args(origins, directions, **aliases), t_max, t_min)

    def occluded(self, origins: Any = None, directions: Any = None, t_max: Any = math.inf, t_min: float = 0.0,
                 **aliases: Any) -> np.ndarray:
        """Whether each of N rays is blocked between t_min and t_max: an (N,) bool array
        (``ray_origins``/``ray_directions`` as in :meth:`intersect`)."""
        return super().occluded(*_ray_args(origins, directions, **aliases), t_max, t_min)

    def render(self, **kwargs: Any) -> Any:
        """Same as ``glint.render(self, **kwargs)``."""
        return render(self, **kwargs)

    def add_spot_light(
        self,
        position: Any,
        look_at: Any,
        intensity: Any,
        cone_angle: float = 30.0,
        falloff_angle: float = 5.0,
        *,
        name: Optional[str] = None,
    ) -> int:
        """Adds a spot light of ``intensity`` (W/sr) inside the cone (degrees) towards
        ``look_at``, fading over the last ``falloff_angle`` degrees; returns its light id."""
        light = {"type": "spot", "position": position, "look_at": look_at, "intensity": intensity,
                 "cone_angle": cone_angle, "falloff_angle": falloff_angle}
        if name is not None:
            light["name"] = name
        self.add({"lights": [light]})
        return self.light_count - 1

    def set_environment(self, file: PathLike, scale: float = 1.0, rotate_y: float = 0.0) -> None:
        """Lights the scene with a latitude-longitude environment map (.hdr, .exr, .pfm),
        importance-sampled by the path tracer; ``rotate_y`` turns it (degrees)."""
        self.add({"sky": {"type": "envmap", "file": os.fspath(file), "scale": scale, "rotate_y": rotate_y}})

    def add(self, fragment: Dict[str, Any]) -> List[int]:
        """Adds materials, meshes, shapes and lights given in the scene format's structure.

        ``fragment`` is a dict like a scene file's tables: ``materials`` (every material
        type, textures as file paths or numpy arrays), ``meshes`` (files or inline arrays),
        ``shapes`` (with ``transform`` and mesh instances), ``lights`` (point, spot,
        directional, sphere, quad), and optionally ``sky`` (gradient, sun, envmap) and
        ``ambient``. Shapes name materials of the fragment or of the scene (a loaded file's,
        or ``scene.material_names``). Returns the ids of the objects added (area lights' emitters included).
        Errors raise :class:`SceneError` naming the key path (``shapes[0].radius``).
        """
        with _TextureFiles() as files:
            ids, warnings = self._add_json(_to_json(fragment, files))
        _warn_all(warnings, 2)
        return ids

    def _repr_png_(self) -> Optional[bytes]:
        """A quick preview (at most 320 pixels wide, 4 samples per pixel) for Jupyter."""
        cam = self.camera
        if cam is None:
            return None
        width = min(320, cam["width"])
        image = render(self, spp=4, width=width, progress=False)
        settings = self.render_settings
        return _glint._encode_png(image, settings["tonemap"], settings["exposure"])


def _ray_args(origins: Any, directions: Any, *, ray_origins: Any = None, ray_directions: Any = None) -> tuple:
    """(origins, directions) of a ray query, given by either name."""
    if ray_origins is not None:
        if origins is not None:
            raise TypeError("give origins or ray_origins, not both")
        origins = ray_origins
    if ray_directions is not None:
        if directions is not None:
            raise TypeError("give directions or ray_directions, not both")
        directions = ray_directions
    if origins is None or directions is None:
        raise TypeError("intersect needs origins and directions, each an (N, 3) array")
    return origins, directions


def _warn_all(messages: List[str], stacklevel: int) -> None:
    for message in messages:
        _warnings.warn(message, SceneWarning, stacklevel=stacklevel + 1)


def load(path: PathLike, camera: Union[str, int, None] = None) -> Scene:
    """Loads any scene file the command line reads: glint TOML, pbrt-v4 (.pbrt), Mitsuba 3
    XML (.xml), glTF 2.0 (.gltf, .glb), or a bare mesh (.obj, .ply, shown as a viewer would).

    ``camera`` picks one of the file's cameras (``glint render --camera``): a name in
    ``scene.cameras`` (a glTF camera node's name, a Mitsuba sensor's ``id``), else an index
    into it; None is the first. An unknown one raises :class:`glint.SceneError` listing them.

    Raises :class:`glint.SceneError` (a ``ValueError``) with the message
    ``file:line:column: field: message`` if the file is invalid or unreadable. The loader's
    warnings are issued as :class:`glint.SceneWarning` with :func:`warnings.warn`.
    """
    scene = Scene()
    which = None if camera is None else str(camera)
    _warn_all(scene._load(os.fspath(path), which), 2)
    return scene


class _TextureFiles:
    """numpy textures in a scene dict become temporary EXR files, read by the loader and
    removed after it."""

    def __enter__(self) -> "_TextureFiles":
        self.dir: Optional[tempfile.TemporaryDirectory] = None
        self.count = 0
        return self

    def path_of(self, array: np.ndarray) -> str:
        a = np.asarray(array, dtype=np.float32)
        if a.ndim == 2:
            a = np.repeat(a[:, :, None], 3, axis=2)
        if a.ndim != 3 or a.shape[2] not in (3, 4) or min(a.shape[:2]) < 1:
            raise ValueError(f"a texture array must have shape (H, W), (H, W, 3) or (H, W, 4), got {a.shape}")
        if self.dir is None:
            self.dir = tempfile.TemporaryDirectory(prefix="glint-textures-")
        self.count += 1
        path = os.path.join(self.dir.name, f"texture{self.count}.exr")
        write_image(path, a[:, :, :3])
        return path

    def __exit__(self, *exc: Any) -> None:
        if self.dir is not None:
            self.dir.cleanup()


def _to_json(d: Any, files: _TextureFiles) -> str:
    """The dict as JSON: numpy arrays of 1 or 2 axes become lists, images texture files."""

    def plain(v: Any) -> Any:
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, np.ndarray) and v.ndim == 3:
            return files.path_of(v)
        if isinstance(v, np.ndarray):
            return v.tolist()
        if isinstance(v, np.generic):
            return v.item()
        if isinstance(v, os.PathLike):
            return os.fspath(v)
        return v

    if not isinstance(d, dict):
        raise TypeError(f"a scene must be a dict, got {type(d).__name__}")
    return json.dumps(plain(d), allow_nan=False)


def load_dict(d: Dict[str, Any]) -> Scene:
    """A scene from Python data in the TOML format's structure (docs/scene-format.md):
    ``{"camera": {...}, "render": {...}, "materials": {...}, "shapes": [...], ...}``.

    It goes through the TOML loader, so it takes exactly what a scene file takes. numpy
    arrays are accepted for vectors, mesh data and (as (H, W, 3) images) textures; file
    paths (meshes, images, environment maps) are relative to the current directory.
    Errors raise :class:`SceneError` naming the key path (``shapes[0].radius``).
    """
    scene = Scene()
    with _TextureFiles() as files:
        _warn_all(scene._load_json(_to_json(d, files)), 2)
    return scene


def material(spec: Optional[Dict[str, Any]] = None, **fields: Any) -> Material:
    """Any material of the scene format, from its fields: ``glint.material(type="conductor",
    metal="gold", roughness=0.2)``, ``glint.material({"type": "plastic", ...})``. Image
    fields take a file path or a numpy (H, W, 3) array."""
    table = dict(spec or {}, **fields)
    with _TextureFiles() as files:
        return _glint._material_json(_to_json(table, files))


def convert(src: PathLike, dst: PathLike) -> List[str]:
    """Converts any scene glint reads to glint's TOML format, like ``glint convert``:
    meshes and images go to a ``NAME_data/`` folder beside ``dst`` (a .toml path). The
    loader's warnings are issued as :class:`SceneWarning`; returns the converter's notes
    (what the TOML format cannot say)."""
    warnings, notes = _glint._convert(os.fspath(src), os.fspath(dst))
    _warn_all(warnings, 2)
    return notes


ProgressArg = Union[None, bool, Callable[[int, int], Any]]


def _progress_callback(progress: ProgressArg, total_hint: str) -> tuple:
    """(callback for the native renderer or None, closer)."""
    if progress is False:
        return None, lambda: None
    if callable(progress) and progress is not True:
        return progress, lambda: None
    try:
        from tqdm.auto import tqdm  # optional dependency
    except ImportError:
        return _text_bar(total_hint)
    bar = None

    def update(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, unit="sample", unit_scale=True, desc=total_hint, leave=False)
        bar.update(done - bar.n)

    def close() -> None:
        if bar is not None:
            bar.close()

    return update, close


def _text_bar(desc: str) -> tuple:
    """A one-line progress bar on stderr when it is a terminal (without tqdm)."""
    if not (hasattr(sys.stderr, "isatty") and sys.stderr.isatty()):
        return None, lambda: None
    shown = [False]

    def update(done: int, total: int) -> None:
        width = 30
        filled = width * done // max(total, 1)
        sys.stderr.write(f"\r{desc} [{'#' * filled}{'.' * (width - filled)}] {100 * done // max(total, 1):3d}%")
        sys.stderr.flush()
        shown[0] = True

    def close() -> None:
        if shown[0]:
            sys.stderr.write("\r" + " " * 60 + "\r")
            sys.stderr.flush()

    return update, close


# Every setting the shared settings layer takes (glint-io's Overrides::NAMES); each is a
# parameter of render below.
_SETTINGS = tuple(_glint._SETTINGS)


def _shutter(value: Any) -> Tuple[float, float]:
    """``(open, close)`` as two floats, or a ValueError naming the setting."""
    try:
        open_, close = value
    except (TypeError, ValueError):
        raise ValueError(f"shutter: expected (open, close) in seconds, found {value!r}") from None
    return (_real(open_, "shutter: expected (open, close) in seconds"), _real(close, "shutter: expected (open, close) in seconds"))


def render(
    scene: Scene,
    spp: Optional[int] = None,
    integrator: Optional[str] = None,
    threads: Optional[int] = None,
    seed: Optional[int] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    max_depth: Optional[int] = None,
    progress: ProgressArg = None,
    *,
    time_limit: Optional[float] = None,
    noise_threshold: Optional[float] = None,
    min_spp: Optional[int] = None,
    sampler: Optional[str] = None,
    filter: Optional[str] = None,
    clamp: Optional[float] = None,
    ray_epsilon: Optional[float] = None,
    light_samples: Optional[int] = None,
    aperture: Optional[float] = None,
    focus_distance: Optional[float] = None,
    aux: bool = False,
    checkpoint: Optional[PathLike] = None,
    checkpoint_interval: float = 60.0,
    resume: Optional[PathLike] = None,
    window: Optional[tuple] = None,
    camera: Union[str, int, None] = None,
    denoise: Optional[bool] = None,
    time: Optional[float] = None,
    shutter: Optional[tuple] = None,
    device: str = "cpu",
    gpu_kernel: Optional[str] = None,
) -> Any:
    """Renders ``scene`` through its camera into an (H, W, 3) float32 array of linear RGB.

    ``device="gpu"`` renders with glint's GPU path tracer (a WGSL kernel through wgpu, on any
    adapter wgpu finds; Mesa's lavapipe on a machine without a GPU), the very function
    ``glint render --device gpu`` calls, with the same settings: any integrator (the path
    tracer; Whitted's and the normals and depth views in the megakernel), any pixel filter,
    and the scene features docs/gpu.md lists. It draws the CPU's random numbers: the path
    tracer's image equals the CPU's statistically (f32 arithmetic in another order changes
    the paths), the others' equal it up to rounding; the same for a seed, bit for bit, on one
    adapter. What it does not implement raises :class:`GpuUnsupportedError` naming the
    feature and what uses it (as the command line says it), before any GPU is looked for:
    motion blur, textures beyond one storage binding (docs/gpu.md, "What it
    refuses"); and so does the option it does not take (``window``). ``aux``, ``denoise``,
    ``checkpoint`` and ``resume`` work as on the CPU (a GPU checkpoint resumes on the GPU,
    bit for bit). Without an adapter it
    raises :class:`GpuUnavailableError` saying how to get one. ``progress`` is reported after
    each pass (one sample of every pixel), and Ctrl-C stops the GPU render after the pass it
    comes in (:class:`RenderInterrupted`, as below). Any other device is a ``ValueError``.
    ``gpu_kernel`` picks the GPU's driver, as ``glint render --gpu-kernel`` does:
    ``"megakernel"`` (None: the default, one invocation per pixel follows a whole path) or
    ``"wavefront"`` (a dispatch per stage over queues of live paths); the two give the same
    image bit for bit (docs/gpu.md). With ``device="cpu"`` it is a ``ValueError``.

    ``time`` (seconds) renders an animated scene file (``scene.animation`` is not None) at
    that time, as ``glint render --time`` does, bit for bit: the file is evaluated at that
    time by the same glint-io function, its cameras included (the scene's camera, if it is
    one of the file's, is taken at that time; one given by ``set_camera`` stays where it
    is). None is the time the file was loaded at (0). A still scene (built in code, or a
    file without animation) is the same at every time: ``time`` is accepted and changes
    nothing. A time that is not a finite number raises ``ValueError``, and so does another
    time on an animated scene changed in code after loading (the file it is evaluated from
    again does not have those changes).

    ``shutter=(open, close)`` (seconds after ``time``) renders motion blur, as ``glint render
    --shutter OPEN,CLOSE`` does, bit for bit: every camera ray samples its own time in the
    interval, and what moves is blurred (None takes the file's ``[camera] shutter``, else an
    instant; ``(t, t)`` is the instant ``time + t`` exactly). open > close raises ``ValueError``.

    ``camera`` renders one of a loaded file's cameras instead, as ``glint render --camera``
    does: a name in ``scene.cameras``, else an index into it (the scene's own camera is
    left as it is). An unknown one raises :class:`glint.SceneError` listing them.

    Every setting of ``glint render`` (same names, snake_case), through the same code:
    for the same scene and settings the floats equal those ``glint render -o x.exr``
    writes. ``None`` takes the scene's setting (its file's ``[render]`` table, else spp=16,
    integrator="whitted", seed=0, max_depth=8). ``integrator``: "path", "whitted",
    "normals" or "depth"; ``sampler``: "sobol" or "independent"; ``filter``: "box",
    "gaussian", "mitchell" or "triangle". ``time_limit`` (seconds) and ``noise_threshold``
    (adaptive sampling after ``min_spp`` samples) stop early. Identical for a seed whatever
    ``threads`` is (None or 0 = all cores).

    ``aux=True`` returns a :class:`RenderResult` (image, albedo, normal, depth, stats).
    ``checkpoint`` saves the render's state to that file every ``checkpoint_interval``
    seconds and at the end; ``resume`` continues from one (same scene and settings; spp may
    grow). Ctrl-C stops within a fraction of a second and raises
    :class:`RenderInterrupted` (a ``KeyboardInterrupt``) whose ``.result`` is the partial
    render. ``progress``: None shows a bar (tqdm in terminals and notebooks if installed,
    else a text bar on a terminal), False nothing, a callable gets
    ``(samples_done, samples_total)``. The GIL is released while rendering.

    ``window=(x0, y0, x1, y1)`` renders only the pixels [x0, x1) x [y0, y1) of the image,
    each exactly as the whole render makes it (adaptive sampling included): a
    (y1 - y0, x1 - x0, 3) tile. Tiles assemble into the whole image (:mod:`glint.farm`).

    ``denoise=True`` (``glint render --denoise``; None takes the scene file's ``[render]
    denoise``) returns the image denoised by Intel Open Image Denoise, guided by the path
    tracer's albedo and normals: the floats ``glint render --denoise`` writes. It needs the
    OIDN library (see :func:`denoise`); a window is never denoised on its own.
    """
    values = locals()
    settings = {k: values[k] for k in _SETTINGS}
    for k in ("checkpoint", "resume"):
        if values[k] is not None:
            values[k] = os.fspath(values[k])
    callback, close = _progress_callback(progress, "glint render")
    try:
        out, warnings, interrupt = scene._render(
            settings, aux, values["checkpoint"], float(checkpoint_interval), values["resume"], callback,
            window=None if window is None else tuple(int(v) for v in window), camera=camera, denoise=denoise,
            time=None if time is None else _real(time, "time: expected a number of seconds"),
            shutter=None if shutter is None else _shutter(shutter), device=_device(device),
            gpu_kernel=gpu_kernel,
        )
    finally:
        close()
    for w in warnings:
        _warnings.warn(w, RuntimeWarning, stacklevel=2)
    result = RenderResult(out) if aux else out["image"]
    if interrupt is not None:
        if isinstance(interrupt, KeyboardInterrupt):
            raise RenderInterrupted(result) from interrupt
        raise interrupt
    return result


def _device(value: Any) -> str:
    """``"cpu"`` or ``"gpu"`` (None: ``"cpu"``); anything else is a ValueError naming both."""
    if value is None:
        return "cpu"
    if isinstance(value, str) and value in ("cpu", "gpu"):
        return value
    raise ValueError(f'device: expected "cpu" or "gpu", found {value!r}')


def denoise(color: Any, albedo: Any = None, normal: Any = None) -> np.ndarray:
    """Denoises an (H, W, 3) linear RGB image with Intel Open Image Denoise (its "RT" filter,
    HDR), guided by an albedo image (each channel in [0, 1]) and a normal image (components
    in [-1, 1]; only beside an albedo) of the same size, as ``glint.render(..., aux=True)``
    returns them. Returns a new float32 array; the same floats as ``glint render --denoise``
    for the same inputs. OIDN runs on one thread: with more, its output varies in the last
    bits from run to run, and glint's results are deterministic. The GIL is released meanwhile.

    OIDN's CPU library is loaded at the first call: from ``GLINT_OIDN_LIB`` (the library file
    or its folder), else the system's ``libOpenImageDenoise.so.1``. ``pip install oidn``
    provides it (folder ``SITE-PACKAGES/oidn/lib.linux.x64``); a RuntimeError says how when
    it is missing. Bad arrays raise ValueError.
    """
    return _glint._denoise(color, albedo, normal)


def _real(value: Any, expected: str) -> float:
    """``value`` as a float; a bool or a non-number is a ValueError: ``expected, found value``.
    (The range is checked on the Rust side, by glint-io's checks that the CLI uses.)"""
    if not isinstance(value, bool):
        try:
            return float(value)
        except (TypeError, ValueError):
            pass
    raise ValueError(f"{expected}, found {value!r}")


def frames(scene: Scene, numbers: Iterable[int], fps: Optional[float] = None,
           out: Optional[PathLike] = None, **settings: Any) -> Iterator[Tuple[int, Any]]:
    """Renders frames of an animated scene, one at a time: yields ``(n, image)`` for each
    frame number ``n`` of ``numbers`` (such as ``range(0, 48)``), as
    ``glint render --frames A-B --fps F`` numbers them.

    Frame ``n`` is ``glint.render(scene, time=n / fps, **settings)``, bit for bit, and the
    CLI's frame ``n``: ``fps`` is the argument, else the file's ``[animation] fps`` (or glTF
    rate), else 24, taken as a 32-bit float as the CLI parses ``--fps``. ``settings`` are
    ``glint.render``'s (spp, width, integrator, aux, progress, device, ...; not ``time``). Every
    frame has the same seed, as on the command line. A still scene gives the same image
    for every frame. Frame numbers are whole numbers from 0; a negative one, or an ``fps``
    that is not a positive finite number, raises ``ValueError`` before any frame renders.

    ``out`` writes the sequence instead, as ``glint render --frames A-B -o out`` does:
    ``out`` names the files with a run of ``#`` for the zero-padded frame number
    (``"frames/f_####.exr"``), each written whole once its frame is done (with the scene's
    tone mapping and exposure, as the CLI writes them), and the generator yields
    ``(n, path)``. A frame whose file exists is skipped (and yielded); an interrupted frame
    (Ctrl-C) keeps its samples in ``PATH.ckpt`` and resumes from it on the next call, which
    removes the checkpoint once the frame is written. A name without ``#`` for more than one
    frame raises ``ValueError``.
    """
    if "time" in settings:
        raise TypeError("frames() takes frame numbers and fps, not time: frame n is at time n / fps")
    if fps is not None:
        fps = _real(fps, "fps: expected a positive number of frames per second")
    numbers = [_frame_number(n) for n in numbers]
    # Times from the Rust side: the CLI's fps rule and n / fps arithmetic, checked now.
    times = scene._frame_times(numbers, fps)
    if out is None:
        # A generator of its own, so that the checks above raise at the call, not at the first frame.
        return ((n, render(scene, time=t, **settings)) for n, t in zip(numbers, times))
    pattern = os.fspath(out)
    paths = [_glint._frame_path(pattern, n) or pattern for n in numbers]
    if len(set(paths)) < len(set(numbers)):
        raise ValueError(f"frames: out={pattern!r}: a sequence needs a run of # in the file name for the frame "
                         "number, such as frame_####.exr")
    for k in ("checkpoint", "resume"):
        if k in settings:
            raise TypeError(f"frames(out=...) keeps each frame's checkpoint beside it: do not pass {k}")
    return _write_frames(scene, numbers, times, paths, settings)


def _write_frames(scene: Scene, numbers: List[int], times: List[float], paths: List[str],
                  settings: Dict[str, Any]) -> Iterator[Tuple[int, str]]:
    """The files of ``glint.frames(out=...)``: skip, resume, write, as ``glint render --frames``."""
    look = scene.render_settings
    for n, t, path in zip(numbers, times, paths):
        checkpoint = path + ".ckpt"
        if os.path.exists(path) and not os.path.exists(checkpoint):
            yield n, path
            continue
        folder = os.path.dirname(path)
        if folder:
            os.makedirs(folder, exist_ok=True)
        resume = checkpoint if os.path.exists(checkpoint) else None
        image = render(scene, time=t, checkpoint=checkpoint, resume=resume, **settings)
        if isinstance(image, RenderResult):
            image = image.image
        write_image(path, image, tonemap=look["tonemap"], exposure=look["exposure"])
        if os.path.exists(checkpoint):
            os.remove(checkpoint)
        yield n, path


def _frame_number(n: Any) -> int:
    """A frame number as an int (numpy's included); a fraction or a bool is a ValueError."""
    if not isinstance(n, bool):
        try:
            return operator.index(n)
        except TypeError:
            pass
    raise ValueError(f"frames: frame numbers are whole numbers from 0, found {n!r}")


def write_image(path: PathLike, image: Any, tonemap: str = "clamp", exposure: float = 0.0) -> None:
    """Writes an (H, W, 3) linear RGB image; the format follows the extension (.png, .exr, .pfm)."""
    _glint._write_image(os.fspath(path), image, tonemap, float(exposure))


def write_png(path: PathLike, image: Any, tonemap: str = "clamp", exposure: float = 0.0) -> None:
    """Writes an 8-bit sRGB PNG: scaled by 2**exposure, tone-mapped (clamp, reinhard, aces)."""
    if not os.fspath(path).lower().endswith(".png"):
        raise ValueError(f"write_png: the path must end in .png, got {os.fspath(path)!r}")
    write_image(path, image, tonemap, exposure)


def write_exr(path: PathLike, image: Any, exposure: float = 0.0) -> None:
    """Writes a linear float32 OpenEXR file (no tone curve; scaled by 2**exposure)."""
    if not os.fspath(path).lower().endswith(".exr"):
        raise ValueError(f"write_exr: the path must end in .exr, got {os.fspath(path)!r}")
    write_image(path, image, "clamp", exposure)


class Image:
    """An (H, W, 3) linear RGB array with a tone mapping, displayed as a PNG in Jupyter.

    ``glint.Image(glint.render(scene))`` in a notebook cell shows the render. ``.array``
    is the numpy array; ``.save(path)`` writes it (.png, .exr or .pfm).
    """

    def __init__(self, array: Any, tonemap: str = "clamp", exposure: float = 0.0) -> None:
        self.array = np.ascontiguousarray(array, dtype=np.float32)
        if self.array.ndim != 3 or self.array.shape[2] != 3:
            raise ValueError(f"image must have shape (H, W, 3), got shape {self.array.shape}")
        self.tonemap = tonemap
        self.exposure = float(exposure)

    @property
    def shape(self) -> tuple:
        """(H, W, 3)."""
        return self.array.shape

    def to_png(self) -> bytes:
        """The image encoded as PNG bytes (tone-mapped, sRGB)."""
        return _glint._encode_png(self.array, self.tonemap, self.exposure)

    def _repr_png_(self) -> bytes:
        return self.to_png()

    def save(self, path: PathLike) -> None:
        """Writes the image; the format follows the extension."""
        write_image(path, self.array, self.tonemap, self.exposure)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        return self.array if dtype is None else self.array.astype(dtype)

    def __repr__(self) -> str:
        h, w, _ = self.array.shape
        return f"<glint.Image {w}x{h}, tonemap={self.tonemap}, exposure={self.exposure}>"
