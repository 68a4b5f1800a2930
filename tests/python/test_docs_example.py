"""docs/python.md's OpenCV example, run as written on a small capture, next
to lfsim's own calibration of the same images."""
import pathlib
import re

import numpy as np
import pytest

import lfsim

cv2 = pytest.importorskip("cv2", reason="OpenCV's Python module (python3-opencv) is not installed")

DOC = pathlib.Path(__file__).resolve().parents[2] / "docs" / "python.md"


def example_namespace():
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    code = "\n".join(line for line in code.splitlines() if not line.startswith("print("))
    ns = {}
    exec(compile(code, str(DOC), "exec"), ns)
    return ns


def test_the_solvepnp_example_runs_and_is_judged_against_truth(small_dataset, tmp_path):
    ds, _, _ = small_dataset
    rot_deg, pos_mm = example_namespace()["judge_solvepnp"](str(ds))
    # A wrong corner order or pixel convention gives degrees and decimetres.
    assert 0 < rot_deg < 0.5 and 0 < pos_mm < 20
    out = tmp_path / "calibration.json"
    cal = lfsim.calibrate(ds, output=out, overlays=False)
    assert cal["failure"] == ""
    v = lfsim.verify(ds, calibrations=[out], output_dir=tmp_path)
    ours = v["verification"]["poses"]
    print(f"\n[docs example] OpenCV ArUco + solvePnP: rotation median {rot_deg:.4f} deg, position median "
          f"{pos_mm:.3f} mm; lfsim calibrate: {ours['rotation_deg']['median']:.4f} deg, "
          f"{ours['translation_mm']['median']:.3f} mm")
