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

import math
import os
import warnings as _warnings
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _glint
from ._glint import Hits, Material, SceneError, __version__, diffuse, emissive, glass, mirror

__all__ = [
    "Scene",
    "Material",
    "Hits",
    "Image",
    "SceneError",
    "SceneWarning",
    "load",
    "render",
    "write_png",
    "write_exr",
    "write_image",
    "diffuse",
    "mirror",
    "glass",
    "emissive",
    "__version__",
]

PathLike = Union[str, "os.PathLike[str]"]


class SceneWarning(UserWarning):
    """A scene file loaded, but something in it is probably not what was meant."""


class Scene(_glint.Scene):
    """A scene: objects, materials, lights, a sky and (optionally) a camera.

    Build one in code (``Scene()``, then ``add_*``) or load a glint TOML file with
    :func:`glint.load`. In Jupyter a scene with a camera displays as a small preview render.
    """

    def intersect(
        self,
        origins: Any = None,
        directions: Any = None,
        t_max: Any = math.inf,
        t_min: float = 0.0,
        *,
        ray_origins: Any = None,
        ray_directions: Any = None,
    ) -> Hits:
        """Nearest hits of N rays (see the stub for the full description).

        ``ray_origins``/``ray_directions`` are accepted as aliases of ``origins`` and
        ``directions`` (trimesh's names).
        """
        origins, directions = _ray_args(origins, directions, ray_origins, ray_directions)
        return super().intersect(origins, directions, t_max, t_min)

    def occluded(
        self,
        origins: Any = None,
        directions: Any = None,
        t_max: Any = math.inf,
        t_min: float = 0.0,
        *,
        ray_origins: Any = None,
        ray_directions: Any = None,
    ) -> np.ndarray:
        """Whether each of N rays is blocked between t_min and t_max: an (N,) bool array."""
        origins, directions = _ray_args(origins, directions, ray_origins, ray_directions)
        return super().occluded(origins, directions, t_max, t_min)

    def render(self, **kwargs: Any) -> np.ndarray:
        """Same as ``glint.render(self, **kwargs)``."""
        return render(self, **kwargs)

    def _repr_png_(self) -> Optional[bytes]:
        """A quick preview (at most 320 pixels wide, 4 samples per pixel) for Jupyter."""
        cam = self.camera
        if cam is None:
            return None
        width = min(320, cam["width"])
        image = render(self, spp=4, width=width, progress=False)
        settings = self.render_settings
        return _glint._encode_png(image, settings["tonemap"], settings["exposure"])


def _ray_args(origins: Any, directions: Any, ray_origins: Any, ray_directions: Any) -> tuple:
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


def load(path: PathLike) -> Scene:
    """Loads a glint TOML scene file (camera, render settings, materials, shapes, lights).

    Raises :class:`glint.SceneError` (a ``ValueError``) with the message
    ``file:line:column: field: message`` if the file is invalid or unreadable. The loader's
    warnings are issued as :class:`glint.SceneWarning` with :func:`warnings.warn`.
    """
    scene = Scene()
    for message in scene._load(os.fspath(path)):
        _warnings.warn(message, SceneWarning, stacklevel=2)
    return scene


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
        return None, lambda: None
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


def render(
    scene: Scene,
    spp: Optional[int] = None,
    integrator: Optional[str] = None,
    threads: int = 0,
    seed: Optional[int] = None,
    width: Optional[int] = None,
    height: Optional[int] = None,
    max_depth: Optional[int] = None,
    progress: ProgressArg = None,
) -> np.ndarray:
    """Renders ``scene`` through its camera into an (H, W, 3) float32 array of linear RGB.

    ``None`` arguments take the scene's settings (its file's ``[render]`` table, else
    spp=16, integrator="whitted", seed=0, max_depth=8; integrator may be "path"). The result is identical for a given
    seed whatever ``threads`` is (0 = all cores). ``progress``: None shows a tqdm bar if tqdm
    is installed, False shows nothing, a callable gets ``(samples_done, samples_total)``.
    The GIL is released while rendering.
    """
    callback, close = _progress_callback(progress, "glint render")
    try:
        return scene._render(spp, integrator, threads, seed, width, height, max_depth, callback)
    finally:
        close()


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
