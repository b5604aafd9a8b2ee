"""The distortion fit: the sufficient-statistics objective, the simplex, and recovery of a known camera."""

from __future__ import annotations

import nlopt
import numpy as np
import pytest

from cmdash_tools.chroma import fit as F
from cmdash_tools.chroma import model as M
from cmdash_tools.synth.uniform import camera_coefficients, render_uniform_frames

W, H = 208, 160


def _random_frames(rng, n, w, h, clip=False):
    frames = []
    for _ in range(n):
        base = rng.uniform(30, 220, 3)
        f = base + rng.normal(0, 12, (h, w, 3))
        frames.append(np.clip(np.round(f), 0 if clip else 1, 255 if clip else 254).astype(np.uint8))
    return frames


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sufficient_statistics_equal_the_pixel_sum(seed):
    rng = np.random.default_rng(seed)
    w, h = 37, 23  # odd sizes: radii and centre at half pixels
    frames = _random_frames(rng, 4, w, h, clip=True)
    radius = M.radius_table(w, h)
    stats, mu_s = F.build_objectives(frames, radius)
    naive, mu_n = F.build_objectives(frames, radius, naive=True)
    np.testing.assert_allclose(mu_s, mu_n, rtol=0, atol=1e-12)
    for c in range(3):
        assert stats[c].npixels == naive[c].npixels
        for _ in range(5):
            coeffs = np.concatenate([rng.normal(0, [3, 0.1, 1e-3]), rng.normal(0, [1, 1e-2, 1e-4])])
            direct = naive[c].sse(coeffs)
            # The expansion is exact: only float rounding separates the two sums.
            assert stats[c].sse(coeffs) == pytest.approx(direct, rel=1e-10, abs=1e-6)
        A1, y1 = stats[c].radial_normal(coeffs[3:], 20.0)
        A2, y2 = naive[c].radial_normal(coeffs[3:], 20.0)
        np.testing.assert_allclose(A1, A2, rtol=1e-9)
        np.testing.assert_allclose(y1, y2, rtol=1e-8, atol=1e-6 * np.abs(y2).max())
        B1, z1 = stats[c].intensity_normal(coeffs[:3])
        B2, z2 = naive[c].intensity_normal(coeffs[:3])
        np.testing.assert_allclose(B1, B2, rtol=1e-9)
        np.testing.assert_allclose(z1, z2, rtol=1e-8, atol=1e-6 * np.abs(z2).max())


def test_clipped_values_are_left_out_of_their_channel():
    rng = np.random.default_rng(4)
    frames = _random_frames(rng, 2, 30, 20, clip=True)
    frames[0][:3, :5, 1] = 255
    frames[1][5:7, :, 0] = 0
    radius = M.radius_table(30, 20)
    stats, mu = F.build_objectives(frames, radius)
    for c in range(3):
        valid = [~F.saturation_mask(f)[..., c] for f in frames]
        assert stats[c].npixels == sum(int(v.sum()) for v in valid)
        for k, f in enumerate(frames):
            assert mu[k, c] == pytest.approx(f[..., c][valid[k]].mean())
    # ...and the same as the pixel sum over the kept pixels.
    naive, _ = F.build_objectives(frames, radius, naive=True)
    coeffs = np.array([1.0, 0.01, -3e-4, 0.5, 0.004, 0.0])
    for c in range(3):
        assert stats[c].sse(coeffs) == pytest.approx(naive[c].sse(coeffs), rel=1e-10)


def test_scaling_round_trip_and_normalisation():
    s = F.Scaling(131.0)
    rng = np.random.default_rng(2)
    for _ in range(10):
        theta = rng.normal(0, 1, 5)
        c = s.to_coefficients(theta)
        assert M.intensity(c[3:], 128.0) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(s.to_theta(c), theta, rtol=1e-12, atol=1e-12)
    c = M.random_coefficients(rng)
    for k in range(3):
        np.testing.assert_allclose(s.to_coefficients(s.to_theta(c[k])), c[k], rtol=1e-12, atol=1e-15)


@pytest.fixture(scope="module")
def camera_fit():
    truth = camera_coefficients(7, W, H)
    frames = [f for _, _, f in render_uniform_frames(12, 21, truth, W, H)]
    return truth, frames, F.fit_frames(frames, W, H)


def test_fit_recovers_the_camera(camera_fit):
    """On noise-free frames of the same camera, the fitted model flattens what the true one flattens.

    The fitted Radial differs from the true one by a constant (the frame mean stands in for the
    true colour, so the fit keeps each frame's mean), so the comparison is about the shape: the
    deviation from the frame mean left after the fitted correction, against the deviation before.
    """
    truth, _, fits = camera_fit
    coeffs = F.coefficients_array(fits)
    r = M.pixel_radius(W, H)
    ri = M.radius_table(W, H).astype(np.float64)
    rng = np.random.default_rng(9)
    for _ in range(4):
        true_colour = np.array([rng.uniform(100, 220), rng.uniform(60, 180), rng.uniform(85, 155)])
        clean = M.distort(np.broadcast_to(true_colour, (H, W, 3)), truth, r)
        for c in range(3):
            p = clean[..., c]
            before = p - p.mean()
            fixed = p - M.radial(coeffs[c, :3], ri) * M.intensity(coeffs[c, 3:], p)
            after = fixed - fixed.mean()
            rms_b, rms_a = np.sqrt(np.mean(before**2)), np.sqrt(np.mean(after**2))
            # Integer radii in the fit leave up to ~0.5 px of radius error: a small floor remains.
            assert rms_a < 0.05 * rms_b + 0.05, (M.CHANNELS[c], rms_b, rms_a)
    # The radial curvature, the main effect, is recovered closely where the distortion is large.
    for c in (0, 1):
        assert coeffs[c, 2] == pytest.approx(truth[c, 2], rel=0.05)


def test_fit_is_normalised_reproducible_and_a_minimum(camera_fit):
    _, frames, fits = camera_fit
    for f in fits:
        assert M.intensity(f.coefficients[3:], 128.0) == pytest.approx(1.0, abs=1e-12)
        assert f.sse_after <= f.sse_start <= f.sse_before
        assert f.sse_after < 0.9 * f.sse_before
    again = F.fit_frames(frames, W, H)
    for a, b in zip(fits, again):
        np.testing.assert_array_equal(a.coefficients, b.coefficients)
    # From no start point at all the simplex reaches the same minimum.
    cold = F.fit_frames(frames, W, H, options=F.FitOptions(use_start=False))
    for a, b in zip(fits, cold):
        assert b.sse_after == pytest.approx(a.sse_after, rel=1e-6)
    # The simplex is the minimiser: no coordinate step from its point improves the objective.
    radius = M.radius_table(W, H)
    objs, _ = F.build_objectives(frames, radius)
    s = F.Scaling(float(radius.max()))
    for obj, fit in zip(objs, fits):
        theta = s.to_theta(fit.coefficients)
        f0 = obj.sse(s.to_coefficients(theta))
        for k in range(5):
            for step in (1e-3, -1e-3):
                t = theta.copy()
                t[k] += step
                assert obj.sse(s.to_coefficients(t)) >= f0 * (1 - 1e-12)


def test_roundoff_stop_keeps_the_best_point(monkeypatch):
    """nlopt's round-off exception ends a run; the fit keeps the best point evaluated before it."""
    rng = np.random.default_rng(3)
    frames = _random_frames(rng, 3, 40, 30)
    radius = M.radius_table(40, 30)
    objs, _ = F.build_objectives(frames, radius)
    real_opt = nlopt.opt
    seen = []

    class RaisingOpt:
        def __init__(self, alg, n):
            self._o = real_opt(alg, n)
            self._f = None

        def set_min_objective(self, f):
            def g(x, grad):
                v = f(x, grad)
                seen.append(v)
                if len(seen) % 40 == 0:
                    raise nlopt.RoundoffLimited("round-off")
                return v
            self._f = g
            self._o.set_min_objective(g)

        def __getattr__(self, name):
            return getattr(self._o, name)

    monkeypatch.setattr(F.nlopt, "opt", RaisingOpt)
    fit = F.fit_channel(objs[0], F.Scaling(float(radius.max())))
    assert fit.stop == "roundoff"
    assert fit.sse_after == pytest.approx(min(seen + [fit.sse_start]), rel=0, abs=0)
    assert objs[0].sse(fit.coefficients) == pytest.approx(fit.sse_after, rel=1e-9)
