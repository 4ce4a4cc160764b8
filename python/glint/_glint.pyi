"""Type stubs of glint's native module ``glint._glint`` (built from crates/glint-py).

Use it through the ``glint`` package, which re-exports these names; ``glint.Scene`` is a
pure-Python subclass of the native ``Scene`` below.

Array arguments accept anything ``numpy.asarray`` takes (lists, float64 arrays,
non-contiguous views); they are converted to float32 (indices to int64) for the core.
A wrong shape raises ``ValueError`` and a wrong dtype ``TypeError``, each naming the
argument and the expected shape.
"""

from os import PathLike
from typing import Dict, List, Optional, Sequence, Tuple, Union, Callable, Any

import numpy as np
import numpy.typing as npt

__version__: str
"""The glint version this module was built from."""

_SETTINGS: List[str]
"""The render settings ``glint.render`` passes on by name (glint-io's ``Overrides::NAMES``)."""

Vec3Like = Union[Sequence[float], npt.NDArray[Any]]
ColorLike = Union[float, Sequence[float], npt.NDArray[Any]]
Triple = Tuple[float, float, float]

class GpuUnsupportedError(ValueError):
    """The GPU path tracer does not implement something the render needs (a scene feature, a
    setting, or an option of ``glint.render`` such as ``aux=True``): the message names it and
    what uses it, worded as ``glint render --device gpu`` words it. Render with
    ``device="cpu"`` instead."""

class GpuUnavailableError(RuntimeError):
    """No GPU to render on: wgpu found no adapter (the message says how to get one, e.g.
    Mesa's lavapipe), or the adapter could not run the kernel."""

class SceneError(ValueError):
    """A scene file could not be loaded (or read).

    ``str(err)`` is ``file:line:column: field: message`` (the position is left out for I/O
    errors, the field for syntax errors). The parts are also attributes.
    """

    file: str
    """The scene file's path as given."""
    line: int
    """1-based line of the offending value; 0 when the file could not be read."""
    column: int
    """1-based column (in characters); 0 with line 0."""
    field: str
    """The field path, like ``shapes[2].radius``; empty for syntax and I/O errors."""
    message: str
    """What was expected and found."""

class Material:
    """A material. Create with :func:`diffuse`, :func:`mirror`, :func:`glass`,
    :func:`emissive`, or any type of the scene format with ``glint.material(...)``."""

    @property
    def kind(self) -> str:
        """The material's type: ``"diffuse"``, ``"mirror"``, ``"glass"``, ``"emissive"``,
        ``"conductor"``, ``"plastic"``, ... (as the core names it)."""

def diffuse(color: Optional[ColorLike] = None) -> Material:
    """A Lambertian material with albedo ``color`` (RGB triple or one grey; default 0.8 grey)."""

def mirror(tint: Optional[ColorLike] = None) -> Material:
    """A perfect mirror; its reflection is multiplied by ``tint`` (default white)."""

def glass(ior: float = 1.5, tint: Optional[ColorLike] = None) -> Material:
    """Smooth glass (exact Fresnel) with index of refraction ``ior``; ``tint`` multiplies both
    reflection and transmission."""

def emissive(radiance: ColorLike) -> Material:
    """An emitter of ``radiance`` (it is seen by the camera but lights nothing by itself:
    use an area light for that)."""

class Hits:
    """The result of :meth:`Scene.intersect`, one entry per ray (N rays)."""

    t: npt.NDArray[np.float32]
    """(N,) distance along each ray, in units of the given direction's length; ``inf`` on a miss."""
    prim_id: npt.NDArray[np.int64]
    """(N,) primitive hit: the triangle's row in ``indices`` for meshes, 0 for analytic
    shapes (spheres, planes, quads); -1 on a miss."""
    instance_id: npt.NDArray[np.int64]
    """(N,) object id (as returned by ``add_*``, or the file's object order); -1 on a miss."""
    point: npt.NDArray[np.float32]
    """(N, 3) hit points (NaN on a miss)."""
    normal: npt.NDArray[np.float32]
    """(N, 3) unit geometric normals, outward (not flipped towards the ray); NaN on a miss."""
    shading_normal: npt.NDArray[np.float32]
    """(N, 3) unit shading normals: interpolated vertex normals on smooth meshes, else
    ``normal``; NaN on a miss."""
    u: npt.NDArray[np.float32]
    """(N,) barycentric u of triangle hits: the hit is (1 - u - v) A + u B + v C for the
    triangle (A, B, C) of ``prim_id``; on a quad the edge coordinates (the hit is
    ``corner + u U + v V``); 0 on spheres and planes, NaN on a miss."""
    v: npt.NDArray[np.float32]
    """(N,) barycentric v (see ``u``)."""
    uv: npt.NDArray[np.float32]
    """(N, 2) surface (texture) coordinates: a mesh's uvs where it has them, else the
    barycentrics, else the shape's own parameterisation; NaN on a miss."""
    @property
    def hit(self) -> npt.NDArray[np.bool_]:
        """(N,) True where the ray hit something."""
    def __len__(self) -> int:
        """The number of rays, N."""

class Scene:
    """A scene: objects (shapes with materials), lights, a sky, an optional camera and
    render defaults. Object ids are returned by ``add_*`` and run from 0 in insertion order
    (an area light also adds one object: its visible surface)."""

    def __init__(self) -> None:
        """An empty scene: no objects, black sky, no camera."""
    def _load(self, path: Union[str, PathLike[str]], camera: Optional[str] = None) -> List[str]:
        """Replaces this scene with a scene file's (any format), through camera ``camera`` (a name or index)
        if given; returns its warnings (use ``glint.load``)."""
    @property
    def cameras(self) -> List[str]:
        """The names of the loaded file's cameras, in order (empty for a scene built in code)."""
    def select_camera(self, which: Union[str, int]) -> None:
        """Makes one of the file's cameras (a name in ``cameras``, else an index) the scene's camera;
        raises :class:`SceneError` listing them otherwise."""
    def _load_json(self, json: str) -> List[str]:
        """Replaces this scene with one given as JSON in the TOML's structure (use ``glint.load_dict``)."""
    def _add_json(self, json: str) -> Tuple[List[int], List[str]]:
        """Adds a scene fragment given as JSON (use ``glint.Scene.add``): (object ids, warnings)."""
    def add_sphere(
        self, center: Vec3Like, radius: float, material: Union[Material, str, None] = None, *, name: Optional[str] = None
    ) -> int:
        """Adds a sphere; returns its object id. ``material``: a :class:`Material`, the name
        of a material in the scene (``material_names``), or None for 0.8 grey diffuse."""
    def add_plane(
        self, point: Vec3Like, normal: Vec3Like, material: Union[Material, str, None] = None, *, name: Optional[str] = None
    ) -> int:
        """Adds an infinite plane through ``point`` facing ``normal``; returns its object id."""
    def add_quad(
        self,
        corner: Vec3Like,
        u: Vec3Like,
        v: Vec3Like,
        material: Union[Material, str, None] = None,
        *,
        name: Optional[str] = None,
    ) -> int:
        """Adds the parallelogram ``corner + a*u + b*v`` (a, b in [0, 1]); returns its object id."""
    def add_mesh(
        self,
        vertices: npt.ArrayLike,
        indices: npt.ArrayLike,
        material: Union[Material, str, None] = None,
        normals: Optional[npt.ArrayLike] = None,
        *,
        name: Optional[str] = None,
    ) -> int:
        """Adds a triangle mesh: ``vertices`` (N, 3) floats, ``indices`` (M, 3) integers in
        [0, N), optional per-vertex ``normals`` (N, 3) for smooth shading. Returns its object
        id. Zero-area triangles are skipped with a warning (they can never be hit)."""
    def add_instance(
        self,
        object_id: int,
        matrix: npt.ArrayLike,
        material: Union[Material, str, None] = None,
        *,
        name: Optional[str] = None,
    ) -> int:
        """Adds another copy of object ``object_id``'s shape placed by ``matrix`` (4x4 or 3x4,
        world from local, rows first), sharing a mesh's triangles and BVH; ``material``
        defaults to the object's. Returns the new object id."""
    def add_point_light(self, position: Vec3Like, intensity: ColorLike, *, name: Optional[str] = None) -> int:
        """Adds a point light of radiant intensity ``intensity`` (W/sr); returns its light id."""
    def add_directional_light(
        self, direction: Vec3Like, irradiance: ColorLike, *, name: Optional[str] = None
    ) -> int:
        """Adds a light from infinitely far, travelling along ``direction``; returns its light id."""
    def add_sphere_light(
        self, center: Vec3Like, radius: float, radiance: ColorLike, *, name: Optional[str] = None
    ) -> int:
        """Adds a spherical area light (soft shadows) and its visible emissive sphere;
        returns its light id (see :meth:`light_object` for the object id)."""
    def add_quad_light(
        self, corner: Vec3Like, u: Vec3Like, v: Vec3Like, radiance: ColorLike, *, name: Optional[str] = None
    ) -> int:
        """Adds a parallelogram area light emitting towards ``u x v``; returns its light id."""
    def light_object(self, light_id: int) -> Optional[int]:
        """The object id of an area light's visible surface; None for point/directional lights."""
    def set_sky(
        self,
        color: Optional[ColorLike] = None,
        *,
        horizon: Optional[ColorLike] = None,
        zenith: Optional[ColorLike] = None,
        ground: Optional[ColorLike] = None,
    ) -> None:
        """Sets a constant sky ``color``, or a gradient from ``horizon`` (default white) to
        ``zenith`` (default light blue) with ``ground`` (default 0.2 grey) below the horizon."""
    @property
    def sky(self) -> Tuple[str, List[Triple]]:
        """``("constant", [color])`` or ``("gradient", [horizon, zenith, ground])``. Assign a
        colour or a dict with keys horizon/zenith/ground."""
    @sky.setter
    def sky(self, value: Union[ColorLike, Dict[str, ColorLike]]) -> None: ...
    @property
    def ambient(self) -> Triple:
        """Constant ambient light on diffuse surfaces (Whitted's ambient term); default black."""
    @ambient.setter
    def ambient(self, value: ColorLike) -> None: ...
    def set_camera(
        self,
        eye: Vec3Like,
        look_at: Vec3Like,
        up: Optional[Vec3Like] = None,
        fov: Optional[float] = None,
        width: Optional[int] = None,
        height: Optional[int] = None,
        aperture: float = 0.0,
        focus_distance: Optional[float] = None,
    ) -> None:
        """Sets the camera; ``up`` defaults to (0, 1, 0), ``fov`` (vertical, degrees) to 40,
        width/height to the current camera's (640 x 360 for a new scene). ``aperture`` > 0
        (the lens radius) makes a thin lens, sharp at ``focus_distance`` (default: the
        distance to ``look_at``)."""
    @property
    def camera(self) -> Optional[Dict[str, Any]]:
        """The camera (eye, look_at, up, fov, width, height, aperture, focus_distance), or
        None if not set."""
    @property
    def render_settings(self) -> Dict[str, Any]:
        """Render defaults: spp, seed, integrator, max_depth, light_samples, sampler, filter,
        time_limit, noise_threshold, min_spp, clamp, tonemap, exposure (from the scene
        file's ``[render]`` table, else glint's defaults)."""
    @property
    def animation(self) -> Optional[Dict[str, Any]]:
        """What a loaded file's animation spans, as ``glint info --json`` gives it: start and
        end (seconds: the first and last key times), fps (the file's frame rate, else 24),
        fps_from_file (bool) and animated (how many things move); None for a still scene."""
    def _frame_times(self, numbers: List[int], fps: Optional[float] = None) -> List[float]:
        """The times of frames ``numbers`` (use ``glint.frames``): n / fps, with fps the
        argument, else the file's, else 24, as ``glint render --frames --fps``. Raises
        ValueError for an fps that is not positive and finite or a negative frame number."""
    @property
    def object_count(self) -> int:
        """The number of objects."""
    @property
    def light_count(self) -> int:
        """The number of lights."""
    @property
    def object_names(self) -> List[str]:
        """Object names, indexed by object id."""
    @property
    def material_names(self) -> List[str]:
        """Names of the scene's materials (usable as ``material=``)."""
    def material(self, name: str) -> Material:
        """The material called ``name``."""
    def bounds(self) -> Optional[Tuple[Triple, Triple]]:
        """Bounds ``(lo, hi)`` of the bounded objects (planes excluded), or None."""
    def build_accel(self) -> None:
        """Builds the BVH now; otherwise it is built lazily before the first query or render
        after a change."""
    def intersect(
        self,
        origins: npt.ArrayLike,
        directions: npt.ArrayLike,
        t_max: Union[float, npt.ArrayLike, None] = ...,
        t_min: float = 0.0,
    ) -> Hits:
        """Nearest hits of N rays ``origins + t * directions`` with ``t_min <= t <= t_max``.

        ``origins``/``directions``: (N, 3) arrays (directions need not be unit length: ``t``
        is in units of their length). ``t_max``: a number (default inf) or an (N,) array.
        Runs on all cores with the GIL released. ``glint.Scene.intersect`` also accepts
        ``ray_origins=``/``ray_directions=`` (trimesh's names)."""
    def occluded(
        self,
        origins: npt.ArrayLike,
        directions: npt.ArrayLike,
        t_max: Union[float, npt.ArrayLike, None] = ...,
        t_min: float = 0.0,
    ) -> npt.NDArray[np.bool_]:
        """Whether each ray hits anything with ``t_min <= t <= t_max``: an (N,) bool array.
        Stops at the first blocker found (faster than ``intersect``)."""
    def _render(
        self,
        settings: Dict[str, Any],
        aux: bool = False,
        checkpoint: Optional[str] = None,
        checkpoint_interval: float = 60.0,
        resume: Optional[str] = None,
        progress: Optional[Callable[[int, int], Any]] = None,
        window: Optional[Tuple[int, int, int, int]] = None,
        camera: Union[str, int, None] = None,
        denoise: Optional[bool] = None,
        time: Optional[float] = None,
        shutter: Optional[Tuple[float, float]] = None,
        device: str = "cpu",
        gpu_kernel: Optional[str] = None,
    ) -> Tuple[Dict[str, Any], List[str], Optional[BaseException]]:
        """The native render (use ``glint.render``): (image, aux images and stats; checkpoint
        warnings; the exception a signal handler raised, which stopped the render).
        ``camera`` renders one of the file's cameras (as ``select_camera`` picks it)
        without changing the scene's own. With ``denoise`` (None: the scene file's), "image"
        is denoised and "noisy" is the render; ``time`` renders an animated file at that time
        (``glint render --time``; a still scene is the same at every time); ``shutter``
        (open, close) renders motion blur over that interval after ``time``
        (``glint render --shutter``; None: the file's shutter); ``device`` "gpu" renders with
        glint-gpu's kernel, as ``glint render --device gpu``."""

def _material_json(json: str) -> Material:
    """A material from its scene-format table as JSON (use ``glint.material``)."""

def _convert(src: Union[str, PathLike[str]], dst: Union[str, PathLike[str]]) -> Tuple[List[str], List[str]]:
    """Converts a scene to glint TOML (use ``glint.convert``): (loader warnings, notes)."""

def read_image(path: Union[str, PathLike[str]]) -> npt.NDArray[np.float32]:
    """Reads an image as an (H, W, 3) float32 array: EXR and PFM as stored (bit for bit),
    PNG decoded from sRGB to linear. Raises OSError."""

def _write_image(path: Union[str, PathLike[str]], image: npt.ArrayLike, tonemap: str = "clamp", exposure: float = 0.0) -> None:
    """Writes an (H, W, 3) image; format by extension (.png, .exr, .pfm). Raises OSError."""

def _encode_png(image: npt.ArrayLike, tonemap: str = "clamp", exposure: float = 0.0) -> bytes:
    """PNG bytes of an (H, W, 3) linear image (scaled by 2**exposure, tone-mapped, sRGB)."""

def _denoise(
    color: npt.ArrayLike,
    albedo: Optional[npt.ArrayLike] = None,
    normal: Optional[npt.ArrayLike] = None,
) -> npt.NDArray[np.float32]:
    """Denoises an (H, W, 3) image with Open Image Denoise (use ``glint.denoise``): guided by
    albedo and normal images of the same size. Raises ValueError for bad arrays and
    RuntimeError when the OIDN library is missing (saying how to get it) or fails."""

def _frame_path(pattern: Union[str, PathLike[str]], n: int) -> Optional[str]:
    """Frame ``n``'s file from a ``#`` pattern, as ``glint render --frames -o`` names it
    (use ``glint.frames(out=...)``); None when the name has no ``#``."""
