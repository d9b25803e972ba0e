"""The generalised smooth slider of appendix A collapses onto eq. (dk) for the rectangle."""

import numpy as np
import pytest

from flatpush import InvalidInputError, SliderPusher
from flatpush.smooth_slider import SmoothSlider


@pytest.mark.parametrize("beta", ["uniform", "limit_surface"])
def test_rectangle_face_collapses_onto_dk(beta: str) -> None:
    rect = SliderPusher(1.3, 0.8, 0.0, beta=beta)  # a point pusher: alpha = b/2
    smooth = SmoothSlider.rectangle_face(rect.length, rect.beta)
    rng = np.random.default_rng(3)
    n = 200
    phi = rng.uniform(-0.9, 0.9, n) * np.arctan(rect.width / rect.length)
    theta = rng.uniform(-np.pi, np.pi, n)
    xy = rng.normal(size=(n, 2))
    u = rng.normal(size=(n, 2))
    c = 0.5 * rect.length * np.tan(phi)
    generic = smooth.dynamics(np.column_stack([xy, theta, phi]), u)
    dk = rect.dynamics(np.column_stack([xy, theta, c]), u)
    np.testing.assert_allclose(generic[:, :3], dk[:, :3], rtol=1e-12, atol=1e-12)
    # c = (b/2) tan(phi) so cdot = (b / (2 cos^2 phi)) phidot
    np.testing.assert_allclose(0.5 * rect.length / np.cos(phi) ** 2 * generic[:, 3], dk[:, 3], atol=1e-12)
    np.testing.assert_allclose(
        smooth.contact_offset(phi), np.column_stack([c, -np.full(n, 0.5 * rect.length)])
    )


def test_disk_beta_and_pure_translation() -> None:
    radius = 0.5
    disk = SmoothSlider.from_outline(lambda p: np.full_like(p, radius), np.zeros_like)
    # uniform disk: beta^2 = R^2 / 2
    assert disk.beta == pytest.approx(radius / np.sqrt(2.0), rel=1e-10)
    # r' = 0: a push through the centre translates the disk along the normal, no rotation
    rate = disk.dynamics([0.0, 0.0, 0.3, 0.2], [0.0, 1.0])
    assert rate[2] == pytest.approx(0.0, abs=1e-14)
    np.testing.assert_allclose(rate[:2], [-np.sin(0.5), np.cos(0.5)], atol=1e-14)


def test_off_centre_outline_is_rejected() -> None:
    # a circle through the origin (r = cos phi for |phi| < pi/2 shifted) has its centroid elsewhere
    with pytest.raises(
        InvalidInputError, match="radius: expected an outline whose centroid is at the origin"
    ):
        SmoothSlider.from_outline(lambda p: 1.0 + 0.5 * np.cos(p), lambda p: -0.5 * np.sin(p))
