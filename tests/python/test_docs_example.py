"""docs/python.md's OpenCV example, run as written on a small capture and
judged by lfsim.verify, next to lfsim's own calibration of the same images."""
import pathlib
import re

import numpy as np
import pytest

import lfsim

cv2 = pytest.importorskip("cv2", reason="OpenCV's Python module (python3-opencv) is not installed")

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


def example_functions():
    """The example's definitions (the lines before its first call)."""
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    definitions = code.split("\nsolvepnp_trajectory(")[0]
    ns = {}
    exec(compile(definitions, str(DOC), "exec"), ns)
    return ns


def rotation_deg(R):
    return np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))


def test_quaternions_of_the_example_invert_to_their_rotation():
    quat = example_functions()["quat_xyzw"]
    rng = np.random.default_rng(2)
    for _ in range(50):
        rvec = rng.normal(size=3)
        rvec *= rng.uniform(0, np.pi) / np.linalg.norm(rvec)
        R = cv2.Rodrigues(rvec)[0]
        x, y, z, w = quat(R)
        Q = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        np.testing.assert_allclose(Q, R, atol=1e-12)
    # a half turn, where the trace formula divides by zero
    np.testing.assert_allclose(np.abs(quat(np.diag([1.0, -1.0, -1.0]))), [1, 0, 0, 0], atol=1e-12)


def test_the_solvepnp_example_is_judged_by_verify_against_truth(small_dataset, tmp_path):
    ds, _, _ = small_dataset
    tum = tmp_path / "solvepnp.tum"
    example_functions()["solvepnp_trajectory"](str(ds), str(tum))
    judged = lfsim.verify(ds, poses=tum, align="none", output_dir=tmp_path / "judged")
    poses = judged["verification"]["poses"]
    # the same errors recomputed here from the TUM file and truth.json
    truth = lfsim.truth(ds)["views"]
    rows = np.loadtxt(tum)
    assert len(rows) == len(truth)
    quat = example_functions()["quat_xyzw"]
    errs = []
    for row, view in zip(rows, truth):
        R_true = view["T_world_cam"][:3, :3]
        x, y, z, w = row[4:]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        errs.append(rotation_deg(R.T @ R_true))
    assert poses["rotation_deg"]["median"] == pytest.approx(np.median(errs), abs=1e-6)
    # A wrong corner order or pixel convention gives degrees and decimetres.
    assert poses["rotation_deg"]["median"] < 0.5 and poses["translation_mm"]["median"] < 20
    cal_file = tmp_path / "calibration.json"
    assert lfsim.calibrate(ds, output=cal_file, overlays=False)["failure"] == ""
    ours = lfsim.verify(ds, calibrations=[cal_file], output_dir=tmp_path / "ours")["verification"]["poses"]
    print(f"\n[docs example] OpenCV ArUco + solvePnP: rotation median {poses['rotation_deg']['median']:.4f} deg, "
          f"translation median {poses['translation_mm']['median']:.3f} mm; lfsim calibrate: "
          f"{ours['rotation_deg']['median']:.4f} deg, {ours['translation_mm']['median']:.3f} mm")
