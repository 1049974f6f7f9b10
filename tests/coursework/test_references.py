"""Tests of ivrkit.coursework.references: the stand-ins take and return what the students' do."""

import numpy as np
import pytest

from ivrkit import vision
from ivrkit.coursework import references


def test_closest_point_is_the_kits_midpoint_without_the_gap():
    rng = np.random.default_rng(7)
    for _ in range(20):
        o1, d1, o2, d2 = rng.normal(size=(4, 3)) * 4
        point = references.closest_point(o1, d1, o2, d2)
        expected, _ = vision.intersect_rays(o1, d1, o2, d2)
        assert point.shape == (3,)
        np.testing.assert_allclose(point, expected)


def test_closest_point_of_rays_through_a_point_is_that_point():
    rng = np.random.default_rng(8)
    p = rng.normal(size=3)
    o1, o2 = rng.normal(size=(2, 3)) * 10
    np.testing.assert_allclose(references.closest_point(o1, 2.0 * (p - o1), o2, 0.3 * (p - o2)), p)


def test_parallel_rays_are_refused():
    with pytest.raises(ValueError, match="parallel"):
        references.closest_point([0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0])


def _direct_response(mask, template, known):
    """The correlation coefficient over each window's known pixels, one window at a time."""
    h, w = template.shape
    pad = ((h // 2, h // 2), (w // 2, w // 2))
    mask_p = np.pad(mask.astype(float), pad)
    known_p = np.pad(np.maximum(known, mask).astype(float), pad)
    out = np.zeros(mask.shape)
    for v in range(mask.shape[0]):
        for u in range(mask.shape[1]):
            use = known_p[v:v + h, u:u + w] > 0
            t, m = template[use].astype(float), mask_p[v:v + h, u:u + w][use]
            if len(t):
                dt, dm = t - t.mean(), m - m.mean()
                spread = np.sqrt((dt ** 2).sum() * (dm ** 2).sum())
                out[v, u] = (dt * dm).sum() / spread if spread > 1e-9 else 0.0
    return out


def test_template_response_is_the_correlation_over_the_known_pixels():
    rng = np.random.default_rng(9)
    for _ in range(4):
        mask = rng.random((14, 17)) < 0.4
        template = rng.random((5, 7)) < 0.5
        known = rng.random((14, 17)) < 0.75
        for given, expected_known in ((None, np.ones_like(known)), (known, known)):
            got = references.template_response(mask, template, given)
            np.testing.assert_allclose(got, _direct_response(mask, template, expected_known),
                                       atol=1e-6)


def test_template_response_refuses_an_even_template():
    with pytest.raises(ValueError, match=r"template must have odd sides, got shape \(4, 5\)"):
        references.template_response(np.zeros((10, 10)), np.ones((4, 5)))
