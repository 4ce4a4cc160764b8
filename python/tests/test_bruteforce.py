"""intersect against a brute-force numpy ray-sphere intersection on random rays."""

import numpy as np

import glint


def brute_force(o, d, centers, radii):
    """Nearest t > 0 (float64) and sphere index, inf / -1 on a miss."""
    best_t = np.full(len(o), np.inf)
    best_i = np.full(len(o), -1)
    for i, (c, r) in enumerate(zip(centers, radii)):
        m = o - c
        a = np.einsum("ij,ij->i", d, d)
        b = np.einsum("ij,ij->i", m, d)
        cc = np.einsum("ij,ij->i", m, m) - r * r
        disc = b * b - a * cc
        ok = disc >= 0
        sq = np.sqrt(np.where(ok, disc, 0))
        t0 = (-b - sq) / a
        t1 = (-b + sq) / a
        t = np.where(t0 > 1e-9, t0, np.where(t1 > 1e-9, t1, np.inf))
        t = np.where(ok, t, np.inf)
        better = t < best_t
        best_t = np.where(better, t, best_t)
        best_i = np.where(better, i, best_i)
    return best_t, best_i


def test_random_rays_against_random_spheres():
    rng = np.random.default_rng(1234)
    k = 40
    centers = rng.uniform(-10, 10, size=(k, 3))
    radii = rng.uniform(0.3, 2.0, size=k)
    s = glint.Scene()
    for c, r in zip(centers, radii):
        s.add_sphere(c, float(r))
    n = 20_000
    o = rng.uniform(-15, 15, size=(n, 3))
    d = rng.normal(size=(n, 3))
    # Compare in the precision glint uses: float32 inputs.
    centers32, radii32 = centers.astype(np.float32), radii.astype(np.float32)
    o32, d32 = o.astype(np.float32), d.astype(np.float32)
    ref_t, ref_i = brute_force(o32.astype(np.float64), d32.astype(np.float64),
                               centers32.astype(np.float64), radii32.astype(np.float64))
    hits = s.intersect(o, d)  # float64 in, converted
    same_hit = np.isfinite(hits.t) == np.isfinite(ref_t)
    assert same_hit.mean() > 0.999, same_hit.mean()
    both = np.isfinite(hits.t) & np.isfinite(ref_t)
    assert both.sum() > 1000  # the test means something
    rel = np.abs(hits.t[both] - ref_t[both]) / np.maximum(ref_t[both], 1e-3)
    assert np.mean(rel < 1e-4) > 0.999, np.max(rel)
    assert np.mean(hits.instance_id[both] == ref_i[both]) > 0.999
    # The reported geometry is consistent: points on the surface, unit outward normals.
    idx = hits.instance_id[both]
    p = hits.point[both].astype(np.float64)
    nrm = hits.normal[both].astype(np.float64)
    np.testing.assert_allclose(np.linalg.norm(nrm, axis=1), 1.0, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(p - centers[idx], axis=1), radii[idx], rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(nrm, (p - centers[idx]) / radii[idx, None], atol=2e-3)
    # Misses are marked consistently.
    miss = ~np.isfinite(hits.t)
    assert (hits.instance_id[miss] == -1).all() and (hits.prim_id[miss] == -1).all()
    assert np.isnan(hits.point[miss]).all()
    # occluded agrees with intersect.
    np.testing.assert_array_equal(s.occluded(o, d), np.isfinite(hits.t))
