"""glint.farm: one image rendered as tiles across many processes or machines, on Dask
distributed, bit-identical to ``glint.render`` on one machine.

A render's samples are a pure function of (seed, pixel, sample index), so a tile rendered
anywhere (``glint.render(scene, window=...)``) holds exactly the floats of the same pixels
of the whole render. The farm splits the image into tiles, sends the scene's directory
(packed, content-hashed, broadcast once) to every worker, which loads it once per worker
process, and assembles the tiles. Finished tiles are kept in a job directory beside the
output (``OUT.farm/``), so a driver started again with the same arguments continues where
it stopped. Dask reruns the tiles of a worker that dies; a tile that fails on every retry
stops the render with an error naming the tile and the worker's message.

    python -m glint.farm render scene.toml -o out.exr --spp 64 --workers 4
    python -m glint.farm render scene.toml -o out.exr --address tcp://head:8786

See docs/farm.md.
"""

import argparse
import hashlib
import io
import json
import os
import sys
import tarfile
import tempfile
import threading
import time
from typing import Any, Callable, Dict, List, Optional, Tuple, Union

import numpy as np

import glint

PathLike = Union[str, "os.PathLike[str]"]
Window = Tuple[int, int, int, int]

#: The settings of ``glint render`` the farm passes to every tile (``time_limit`` is
#: refused: when it stops depends on the machine, so tiles would not assemble).
SETTINGS = (
    "width", "height", "spp", "seed", "integrator", "max_depth", "ray_epsilon", "light_samples",
    "sampler", "filter", "aperture", "focus_distance", "noise_threshold", "min_spp", "clamp",
    "threads",
)

#: The largest scene directory the farm packs (bytes); larger ones need a pack_root.
MAX_PACK_BYTES = 8 << 30


class FarmError(RuntimeError):
    """A farm render that cannot go on: a tile failed on every retry, a bad job directory."""


# ---------------------------------------------------------------------------------------
# The scene's files: packed on the driver, unpacked and loaded once per worker process.


def pack_scene(scene_file: PathLike, root: Optional[PathLike] = None) -> Tuple[bytes, str, str]:
    """Packs the directory tree ``root`` (default: the scene file's directory), which must
    hold the scene file and every file it references, into a tar archive: returns (the
    archive's bytes, its SHA-256, the scene file's path inside it). The archive is
    deterministic (sorted names, no times or owners), so the hash names the content.
    Hidden entries and ``*.farm`` job directories are left out."""
    scene_file = os.path.abspath(os.fspath(scene_file))
    if not os.path.isfile(scene_file):
        raise FileNotFoundError(f"{scene_file}: no such scene file")
    root = os.path.abspath(os.fspath(root)) if root is not None else os.path.dirname(scene_file)
    rel = os.path.relpath(scene_file, root)
    if rel.startswith(os.pardir):
        raise ValueError(f"the scene file {scene_file} is not inside the pack root {root}")
    files = []
    for d, dirs, names in os.walk(root):
        dirs[:] = sorted(x for x in dirs if not x.startswith(".") and not x.endswith(".farm"))
        for n in sorted(names):
            p = os.path.join(d, n)
            if not n.startswith(".") and os.path.isfile(p):
                files.append(p)
    total = sum(os.path.getsize(p) for p in files)
    if total > MAX_PACK_BYTES:
        raise ValueError(
            f"{root} holds {total / 2**30:.1f} GiB; give pack_root (--pack-root) a smaller directory "
            "that holds the scene and its files"
        )
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w", format=tarfile.PAX_FORMAT) as tar:
        for p in files:
            info = tarfile.TarInfo(os.path.relpath(p, root).replace(os.sep, "/"))
            info.size = os.path.getsize(p)
            info.mode = 0o644
            with open(p, "rb") as f:
                tar.addfile(info, f)
    data = buf.getvalue()
    return data, hashlib.sha256(data).hexdigest(), rel.replace(os.sep, "/")


_SCENES: Dict[str, Any] = {}
_LOADS = 0  # scenes loaded by this process (tests count them)
_LOCK = threading.Lock()


def _cache_dir() -> str:
    return os.environ.get("GLINT_FARM_CACHE") or os.path.join(tempfile.gettempdir(), "glint-farm-cache")


def _unpack(data: bytes, digest: str) -> str:
    """The archive unpacked in this machine's cache (once per content hash)."""
    target = os.path.join(_cache_dir(), digest)
    if os.path.isfile(os.path.join(target, ".complete")):
        return target
    if hashlib.sha256(data).hexdigest() != digest:
        raise FarmError(f"the scene archive does not match its hash {digest[:12]}")
    os.makedirs(_cache_dir(), exist_ok=True)
    tmp = tempfile.mkdtemp(prefix=f"{digest[:12]}-", dir=_cache_dir())
    with tarfile.open(fileobj=io.BytesIO(data)) as tar:
        if hasattr(tarfile, "data_filter"):
            tar.extractall(tmp, filter="data")
        else:  # pragma: no cover - Pythons before the extraction filters
            for m in tar.getmembers():
                if m.name.startswith("/") or ".." in m.name.split("/") or not m.isfile():
                    raise FarmError(f"unsafe entry {m.name!r} in the scene archive")
            tar.extractall(tmp)
    open(os.path.join(tmp, ".complete"), "w").close()
    try:
        os.rename(tmp, target)
    except OSError:  # another process unpacked it first
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return target


def _worker_scene(data: bytes, digest: str, rel: str) -> Any:
    """The scene of the archive, loaded (and its acceleration structure built) once per
    worker process and content hash."""
    global _LOADS
    with _LOCK:
        scene = _SCENES.get(digest)
        if scene is None:
            import warnings

            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the driver has shown the loader's warnings
                scene = glint.load(os.path.join(_unpack(data, digest), rel))
            _SCENES[digest] = scene
            _LOADS += 1
        return scene


def render_tile(data: bytes, digest: str, rel: str, settings: Dict[str, Any], window: Window) -> Dict[str, Any]:
    """One work unit, run on a worker: the tile's image, who rendered it and how long it took."""
    who = _worker_name()
    try:
        start = time.perf_counter()
        scene = _worker_scene(data, digest, rel)
        s = dict(settings)
        if s.get("threads") is None:
            s["threads"] = _threads_per_task()
        image = glint.render(scene, progress=False, window=window, **s)
        return {"image": image, "worker": who, "seconds": time.perf_counter() - start, "loads": _LOADS}
    except Exception as e:
        raise FarmError(f"worker {who}: {type(e).__name__}: {e}") from e


def _worker_name() -> str:
    try:
        from distributed import get_worker

        w = get_worker()
        return str(w.name) if w.name is not None and str(w.name) != w.address else w.address
    except Exception:
        return f"pid {os.getpid()}"


def _threads_per_task() -> int:
    """The machine's cores shared among the worker's task threads."""
    try:
        from distributed import get_worker

        w = get_worker()
        n = getattr(getattr(w, "state", None), "nthreads", None) or w.nthreads
    except Exception:
        n = 1
    return max(1, (os.cpu_count() or 1) // max(1, n))


# ---------------------------------------------------------------------------------------
# The driver.


def _round(x: float) -> int:
    return int(x + 0.5)  # Rust's f64::round for positive numbers (glint_io's Overrides)


def image_size(scene: Any, width: Optional[int], height: Optional[int]) -> Tuple[int, int]:
    """The image size ``glint render`` uses: one side alone keeps the camera's aspect."""
    cam = scene.camera
    if cam is None:
        raise ValueError("the scene has no camera")
    w0, h0 = cam["width"], cam["height"]
    if width is None and height is None:
        return w0, h0
    if width is not None and height is not None:
        return int(width), int(height)
    if width is not None:
        return int(width), max(1, _round(int(width) * h0 / w0))
    assert height is not None
    return max(1, _round(int(height) * w0 / h0)), int(height)


def tiles(width: int, height: int, tile: int) -> List[Window]:
    """The tiles of a width x height image, row by row: (x0, y0, x1, y1), clipped at the edges."""
    if tile < 1:
        raise ValueError(f"tile: {tile}: expected at least 1 pixel")
    return [
        (x, y, min(x + tile, width), min(y + tile, height))
        for y in range(0, height, tile)
        for x in range(0, width, tile)
    ]


class FarmResult:
    """A finished farm render: ``image`` (H, W, 3), ``rendered`` and ``resumed`` (tiles
    rendered now, tiles taken from the job directory), ``workers`` ({name: {"tiles": n,
    "seconds": rendering time, "loads": scenes the worker process has loaded}}),
    ``seconds`` (the job's wall time)."""

    def __init__(self, image: np.ndarray, rendered: int, resumed: int, workers: Dict[str, Dict[str, float]],
                 seconds: float) -> None:
        self.image, self.rendered, self.resumed = image, rendered, resumed
        self.workers, self.seconds = workers, seconds

    def summary(self) -> str:
        lines = [f"{self.rendered} tiles rendered, {self.resumed} resumed, {self.seconds:.2f} s"]
        for name in sorted(self.workers):
            w = self.workers[name]
            lines.append(f"  {name}: {int(w['tiles'])} tiles, {w['seconds']:.2f} s rendering")
        return "\n".join(lines)


def _job_key(digest: str, rel: str, settings: Dict[str, Any], size: Tuple[int, int], tile: int) -> Dict[str, Any]:
    decisive = {k: v for k, v in settings.items() if k != "threads" and v is not None}
    return {"scene": digest, "file": rel, "settings": decisive, "size": list(size), "tile": tile}


def _open_job(job_dir: str, key: Dict[str, Any]) -> None:
    os.makedirs(job_dir, exist_ok=True)
    path = os.path.join(job_dir, "job.json")
    if os.path.exists(path):
        with open(path) as f:
            try:
                old = json.load(f)
            except ValueError:
                old = None
        if old != key:
            raise FarmError(
                f"{job_dir} holds the tiles of another job (a different scene, settings or tile size); "
                "remove it to start again"
            )
    else:
        _write_atomic(path, json.dumps(key, sort_keys=True).encode())


def _write_atomic(path: str, data: bytes) -> None:
    tmp = f"{path}.{os.getpid()}.tmp"
    with open(tmp, "wb") as f:
        f.write(data)
    os.replace(tmp, path)


def _tile_path(job_dir: str, i: int) -> str:
    return os.path.join(job_dir, f"tile-{i:06d}.npy")


def _load_tile(path: str, window: Window) -> Optional[np.ndarray]:
    x0, y0, x1, y1 = window
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError):
        return None
    return a if a.shape == (y1 - y0, x1 - x0, 3) and a.dtype == np.float32 else None


def _save_tile(path: str, image: np.ndarray) -> None:
    buf = io.BytesIO()
    np.save(buf, np.ascontiguousarray(image, dtype=np.float32), allow_pickle=False)
    _write_atomic(path, buf.getvalue())


def _per_second(rate: float) -> str:
    for scale, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if rate >= scale:
            return f"{rate / scale:.2f} {prefix}samples/s"
    return f"{rate:.0f} samples/s"


class _Bar:
    """One bar for the job: tiles done, samples/s, ETA. tqdm if installed, else a text line;
    nothing when stderr is not a terminal (unless forced); a callable gets (done, total)."""

    def __init__(self, progress: Any, total: int, done: int, samples_per_tile: float) -> None:
        self.total, self.done, self.initial, self.start = total, done, done, time.perf_counter()
        self.samples, self.samples_per_tile = 0.0, samples_per_tile
        self.callback: Optional[Callable[[int, int], Any]] = progress if callable(progress) else None
        self.tqdm: Any = None
        self.text = False
        show = progress is True or (progress is None and sys.stderr.isatty())
        if self.callback is None and show:
            try:
                from tqdm import tqdm

                self.tqdm = tqdm(total=total, initial=done, unit="tile", desc="glint farm", file=sys.stderr)
            except ImportError:
                self.text = True
        self._show()

    def step(self, pixels: int) -> None:
        self.done += 1
        self.samples += pixels * self.samples_per_tile
        rate = self.samples / max(1e-9, time.perf_counter() - self.start)
        if self.tqdm is not None:
            self.tqdm.set_postfix_str(_per_second(rate), refresh=False)
            self.tqdm.update(1)
        self._show(rate)

    def _show(self, rate: float = 0.0) -> None:
        if self.callback is not None:
            self.callback(self.done, self.total)
        elif self.text:
            el = time.perf_counter() - self.start
            new = self.done - self.initial
            eta = el / new * (self.total - self.done) if new > 0 else float("nan")
            sys.stderr.write(f"\rglint farm: {self.done}/{self.total} tiles, {_per_second(rate)}, ETA {eta:.0f} s ")
            sys.stderr.flush()

    def close(self) -> None:
        if self.tqdm is not None:
            self.tqdm.close()
        elif self.text:
            sys.stderr.write("\n")


def render_job(
    scene: PathLike,
    output: Optional[PathLike] = None,
    *,
    tile: int = 64,
    workers: Optional[int] = None,
    address: Optional[str] = None,
    client: Any = None,
    job_dir: Optional[PathLike] = None,
    retries: int = 3,
    pack_root: Optional[PathLike] = None,
    progress: Any = None,
    keep_job: bool = False,
    time_limit: Optional[float] = None,
    **settings: Any,
) -> FarmResult:
    """Renders the scene file ``scene`` as tiles on a Dask cluster; see :func:`render`.
    Returns a :class:`FarmResult` (the image, tiles rendered and resumed, time per worker)."""
    if time_limit is not None:
        raise ValueError("time_limit: a farm render cannot stop at a time limit: when it stops depends on "
                         "each machine's speed, so the tiles would not make one image; give spp instead")
    unknown = set(settings) - set(SETTINGS)
    if unknown:
        raise TypeError(f"unknown render settings: {', '.join(sorted(unknown))}")
    if sum(x is not None for x in (workers, address, client)) > 1:
        raise ValueError("give workers, address or client, not more than one")
    if retries < 0:
        raise ValueError("retries must be >= 0")
    settings = {k: settings.get(k) for k in SETTINGS}
    start = time.perf_counter()
    local = glint.load(scene)  # the loader's errors and warnings, here, before any worker starts
    size = image_size(local, settings["width"], settings["height"])
    settings["width"], settings["height"] = size
    spp = settings["spp"] if settings["spp"] is not None else local.render_settings["spp"]
    data, digest, rel = pack_scene(scene, pack_root)
    units = tiles(size[0], size[1], int(tile))
    if job_dir is None and output is not None:
        job_dir = os.fspath(output) + ".farm"
    done: Dict[int, np.ndarray] = {}
    if job_dir is not None:
        job_dir = os.fspath(job_dir)
        _open_job(job_dir, _job_key(digest, rel, settings, size, int(tile)))
        for i, w in enumerate(units):
            a = _load_tile(_tile_path(job_dir, i), w)
            if a is not None:
                done[i] = a
    resumed = len(done)
    per_worker: Dict[str, Dict[str, float]] = {}
    todo = [i for i in range(len(units)) if i not in done]
    if todo:
        _render_tiles(units, todo, done, per_worker, data, digest, rel, settings, job_dir, retries,
                      workers, address, client, _Bar(progress, len(units), resumed, float(spp)))
    image = np.zeros((size[1], size[0], 3), dtype=np.float32)
    for i, (x0, y0, x1, y1) in enumerate(units):
        image[y0:y1, x0:x1] = done[i]
    if output is not None:
        rs = local.render_settings
        glint.write_image(output, image, rs["tonemap"], rs["exposure"])
        if job_dir is not None and not keep_job:
            import shutil

            shutil.rmtree(job_dir, ignore_errors=True)
    return FarmResult(image, len(todo), resumed, per_worker, time.perf_counter() - start)


def _render_tiles(units: List[Window], todo: List[int], done: Dict[int, np.ndarray],
                  per_worker: Dict[str, Dict[str, float]], data: bytes, digest: str, rel: str,
                  settings: Dict[str, Any], job_dir: Optional[str], retries: int, workers: Optional[int],
                  address: Optional[str], client: Any, bar: _Bar) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:
        raise ImportError("glint.farm needs Dask distributed: pip install distributed") from e
    cluster = None
    own = client is None
    try:
        if client is None:
            if address is None:
                n = int(workers) if workers is not None else max(1, os.cpu_count() or 1)
                if n < 1:
                    raise ValueError("workers must be at least 1")
                if settings["threads"] is None:
                    settings = dict(settings, threads=max(1, (os.cpu_count() or 1) // n))
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=40)
                client = Client(cluster)
            else:
                client = Client(address, timeout=30)
        packed = client.scatter(data, broadcast=True, hash=False)
        bar.start = time.perf_counter()  # the rate and ETA count from here, not from the cluster's start
        token = hashlib.sha256(json.dumps([digest, settings], sort_keys=True).encode()).hexdigest()[:12]
        futures = {}
        for i in todo:
            f = client.submit(render_tile, packed, digest, rel, settings, units[i], retries=retries,
                              key=f"glint-tile-{token}-{i}", pure=False)
            futures[f.key] = (i, f)
        for f in as_completed([f for _, f in futures.values()]):
            i, _ = futures[f.key]
            try:
                r = f.result()
            except Exception as e:
                x0, y0, x1, y1 = units[i]
                for _, g in futures.values():
                    g.cancel()
                raise FarmError(f"tile {i} (x {x0}..{x1}, y {y0}..{y1}) failed after {retries} retries: {e}") from e
            done[i] = r["image"]
            if job_dir is not None:
                _save_tile(_tile_path(job_dir, i), r["image"])
            w = per_worker.setdefault(r["worker"], {"tiles": 0, "seconds": 0.0, "loads": 0})
            w["tiles"] += 1
            w["seconds"] += r["seconds"]
            w["loads"] = max(w["loads"], r["loads"])  # scenes the worker process loaded
            x0, y0, x1, y1 = units[i]
            bar.step((x1 - x0) * (y1 - y0))
            f.release()
    finally:
        bar.close()
        if own and client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def render(scene: PathLike, output: Optional[PathLike] = None, **kwargs: Any) -> np.ndarray:
    """Renders the scene file ``scene`` as tiles on a Dask cluster and returns the (H, W, 3)
    image, float for float ``glint.render(glint.load(scene), **settings)``; writes it to
    ``output`` if given.

    Every setting of ``glint.render`` (``spp``, ``seed``, ``integrator``, ``width``, ...;
    ``noise_threshold`` too, since each pixel's adaptive decisions are its own) except
    ``time_limit``, which is refused. ``tile``: the tiles' side in pixels (64).
    ``workers=K`` starts a local cluster of K worker processes (the default: one per core);
    ``address`` joins a running Dask scheduler; ``client`` uses a ``distributed.Client``.
    ``retries``: how often a failed tile runs again (3); a worker that dies loses only its
    unfinished tiles. With ``output`` (or ``job_dir``) each finished tile is kept in
    ``job_dir`` (default ``OUT.farm``) as it arrives, and a render started again with the
    same arguments renders only the missing tiles; the job directory is removed once the
    image is written (``keep_job=True`` keeps it). The scene's directory (or ``pack_root``)
    is packed and sent to the workers: they need no shared file system. ``progress``: None
    shows a bar on a terminal (tqdm if installed), False nothing, a callable gets
    ``(tiles_done, tiles_total)``.
    """
    return render_job(scene, output, **kwargs).image


# ---------------------------------------------------------------------------------------
# The command line: python -m glint.farm render SCENE -o OUT ...


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m glint.farm", description="Render a glint scene on a Dask cluster.")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("render", help="render a scene file as tiles, bit-identical to `glint render`")
    r.add_argument("scene")
    r.add_argument("-o", "--output", required=True, help="the image to write (.exr, .pfm, .png)")
    r.add_argument("--tile", type=int, default=64, help="tile side in pixels (64)")
    where = r.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="start a local cluster of K worker processes")
    where.add_argument("--address", help="join a running Dask scheduler (tcp://host:8786)")
    r.add_argument("--retries", type=int, default=3, help="reruns of a failed tile (3)")
    r.add_argument("--job-dir", help="where finished tiles are kept (default OUT.farm)")
    r.add_argument("--keep-job", action="store_true", help="keep the job directory after writing the image")
    r.add_argument("--pack-root", help="the directory sent to the workers (default: the scene's)")
    r.add_argument("--no-progress", action="store_true")
    for name, kind in (("width", int), ("height", int), ("spp", int), ("seed", int), ("integrator", str),
                       ("max-depth", int), ("ray-epsilon", float), ("light-samples", int), ("sampler", str),
                       ("filter", str), ("aperture", float), ("focus-distance", float),
                       ("time-limit", float), ("noise-threshold", float), ("min-spp", int), ("clamp", float),
                       ("threads", int)):
        r.add_argument(f"--{name}", type=kind)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    args = _parser().parse_args(argv)
    settings = {k: getattr(args, k) for k in SETTINGS}
    try:
        result = render_job(
            args.scene, args.output, tile=args.tile, workers=args.workers, address=args.address,
            job_dir=args.job_dir, retries=args.retries, pack_root=args.pack_root,
            progress=False if args.no_progress else None, keep_job=args.keep_job,
            time_limit=args.time_limit, **settings,
        )
    except (FarmError, ValueError, TypeError, OSError) as e:
        print(f"glint farm: error: {e}", file=sys.stderr)
        return 1
    print(result.summary(), file=sys.stderr)
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    # Through the imported module, so that the workers find render_tile as glint.farm's.
    from glint.farm import main as _main

    sys.exit(_main())
