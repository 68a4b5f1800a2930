"""lfsim.Camera against OpenCV's projection written out in numpy."""
import numpy as np
import pytest

import lfsim


def opencv_projection(P, fx, fy, cx, cy, d):
    """OpenCV's pinhole with k1, k2, p1, p2, k3 (cv::projectPoints), by hand."""
    k1, k2, p1, p2, k3 = d
    x, y = P[:, 0] / P[:, 2], P[:, 1] / P[:, 2]
    r2 = x * x + y * y
    radial = 1 + k1 * r2 + k2 * r2 ** 2 + k3 * r2 ** 3
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.stack([fx * xd + cx, fy * yd + cy], axis=1)


def test_project_matches_the_formula_and_unproject_inverts_it():
    d = [-0.12, 0.03, 0.001, -0.0007, 0.0]
    cam = lfsim.Camera(800, 600, 610.0, 612.0, cx=401.3, cy=298.7, dist=d)
    rng = np.random.default_rng(4)
    P = np.column_stack([rng.uniform(-0.6, 0.6, 500), rng.uniform(-0.45, 0.45, 500), rng.uniform(0.8, 3.0, 500)])
    uv, ok = cam.project(P)
    assert uv.shape == (500, 2) and uv.dtype == np.float64 and ok.all()
    np.testing.assert_allclose(uv, opencv_projection(P, 610.0, 612.0, 401.3, 298.7, d), rtol=0, atol=1e-9)
    rays, ok = cam.unproject(uv)
    assert ok.all()
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(rays, P / np.linalg.norm(P, axis=1)[:, None], atol=1e-9)


def test_points_without_a_projection_are_flagged_and_nan():
    cam = lfsim.Camera(640, 480, 500.0, 500.0)
    P = np.array([[0.1, 0.2, 1.0], [0.0, 0.0, -1.0], [0.3, 0.1, 0.0]])
    uv, ok = cam.project(P)
    assert ok.tolist() == [True, False, False]
    assert np.isnan(uv[1:]).all() and np.isfinite(uv[0]).all()
    # pinhole: the centre of pixel (i, j) is at x = j, y = i; cx = W/2 - 0.5
    assert cam.cx == 319.5 and cam.cy == 239.5
    np.testing.assert_allclose(cam.K, [[500, 0, 319.5], [0, 500, 239.5], [0, 0, 1]])


def test_bad_arrays_and_models_raise_value_error():
    cam = lfsim.Camera(640, 480, 500.0, 500.0)
    with pytest.raises(ValueError, match="N x 3"):
        cam.project(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="N x 2"):
        cam.unproject(np.zeros((4, 3)))
    with pytest.raises(ValueError):
        lfsim.Camera(640, 480, -1.0, 500.0)
    with pytest.raises(ValueError, match="at most 5"):
        lfsim.Camera(640, 480, 500.0, 500.0, dist=[0] * 6)
