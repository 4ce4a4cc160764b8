import pathlib

import numpy as np
import pytest

import glint

REPO = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture
def repo() -> pathlib.Path:
    return REPO


def uv_sphere(center=(0.0, 0.0, 0.0), radius=1.0, rings=64, segments=128):
    """A closed UV sphere mesh: (vertices (N, 3) float64, indices (M, 3) int64)."""
    theta = np.linspace(0.0, np.pi, rings + 1)
    phi = np.linspace(0.0, 2 * np.pi, segments, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    v = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    v = v * radius + np.asarray(center)
    idx = []
    for r in range(rings):
        for s in range(segments):
            a = r * segments + s
            b = r * segments + (s + 1) % segments
            c = (r + 1) * segments + s
            d = (r + 1) * segments + (s + 1) % segments
            if r != 0:
                idx.append((a, b, c))
            if r != rings - 1:
                idx.append((b, d, c))
    return v, np.asarray(idx, dtype=np.int64)


@pytest.fixture
def small_scene() -> glint.Scene:
    """A floor, a glass ball, a mirror ball, a sphere area light (soft shadows) and a camera."""
    s = glint.Scene()
    s.add_plane((0, 0, 0), (0, 1, 0), glint.diffuse((0.7, 0.7, 0.7)))
    s.add_sphere((-1, 1, 0), 1.0, glint.glass(1.5))
    s.add_sphere((1.2, 0.8, 0.3), 0.8, glint.mirror(0.9))
    s.add_sphere_light((2, 4, 1), 0.7, 10.0)
    s.sky = (0.3, 0.5, 0.9)
    s.set_camera((0, 2, 6), (0, 0.8, 0), fov=45, width=40, height=24)
    return s
