"""simulate -> calibrate -> verify -> light field from Python, each result
checked against the files the calls wrote and against truth by a second
computation in numpy."""
import json

import numpy as np
import pytest

import lfsim


def rotation_deg(Ra, Rb):
    c = (np.trace(Ra.T @ Rb) - 1) / 2
    return np.degrees(np.arccos(np.clip(c, -1, 1)))


@pytest.fixture(scope="module")
def calibrated(small_dataset):
    ds, report, calls = small_dataset
    cal = lfsim.calibrate(ds, overlays=False)
    return ds, report, calls, cal


def test_simulate_reports_and_calls_back_per_view(small_dataset):
    ds, report, calls = small_dataset
    assert report["complete"] and report["views"] == 6 and report["views_rendered"] == 6
    assert calls[0] == (0, 6) and calls[-1] == (6, 6) and len(calls) == 7
    assert (ds / "dataset.json").exists() and (ds / "truth.json").exists()


def test_truth_holds_the_views_and_the_tag_corners(small_dataset):
    ds, _, _ = small_dataset
    t = lfsim.truth(ds)
    raw = json.loads((ds / "truth.json").read_text())
    assert [v["name"] for v in t["views"]] == [v["name"] for v in raw["views"]]
    for v in t["views"]:
        R = v["T_world_cam"][:3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    # the truth's own observations are the camera model's projections of the corners
    cam = t["camera"]
    T = {v["name"]: v["T_world_cam"] for v in t["views"]}
    worst = 0.0
    for o in raw["observations"]:
        if o.get("facet", -1) != -1 or o["tag"] not in t["tags"]:
            continue
        Tcw = np.linalg.inv(T[o["view"]])
        X = t["tags"][o["tag"]]["corners_world"]
        P = (Tcw[:3, :3] @ X.T).T + Tcw[:3, 3]
        uv, ok = cam.project(P)
        for k, c in enumerate(o["corners_px"]):
            if c is not None and ok[k]:
                worst = max(worst, float(np.hypot(*(uv[k] - np.array(c)))))
    assert worst < 1e-6


def test_calibrate_and_verify_agree_with_the_files_and_with_numpy(calibrated):
    ds, _, _, cal = calibrated
    assert cal["failure"] == "" and cal["views_ok"] == 6
    assert cal["calibration"] == json.loads((ds / "calibration.json").read_text())
    v = lfsim.verify(ds)
    assert v["passed"], v["failures"]
    assert v["verification"] == json.loads((ds / "verification.json").read_text())
    # rotation errors recomputed here from the two files' poses
    truth = {x["name"]: x["T_world_cam"] for x in lfsim.truth(ds)["views"]}
    errs = [rotation_deg(np.array(x["T_world_cam"])[:3, :3], truth[x["name"]][:3, :3])
            for x in cal["calibration"]["views"]]
    assert np.median(errs) == pytest.approx(v["verification"]["poses"]["rotation_deg"]["median"], abs=1e-9)
    with pytest.raises(ValueError, match="rotation_deg_median"):
        lfsim.verify(ds, thresholds={"rotation_deg_median": -1})
    tight = lfsim.verify(ds, thresholds={"rotation_deg_median": 1e-9})
    assert not tight["passed"] and any("rotation_deg_median" in f for f in tight["failures"])


def test_a_verified_capture_builds_a_slab_that_renders_its_own_views(calibrated, tmp_path):
    ds, _, _, _ = calibrated
    b = lfsim.lightfield_build(ds, tmp_path / "lf.slab")
    assert b["views"] == 6 and not b["forced"] and "passed" in b["gate"]
    lf = lfsim.LightField(tmp_path / "lf.slab")
    t = lfsim.truth(ds)
    view = lf.render(t["camera"], t["views"][0]["T_world_cam"], method="nearest")
    assert view["rgb"].shape == (480, 640, 3) and view["covered"].mean() > 0.9
    with pytest.raises(ValueError, match="expected"):
        lf.render(t["camera"], t["views"][0]["T_world_cam"], method="no_such_method")
    with pytest.raises(ValueError, match="rigid"):
        lf.render(t["camera"], 2 * np.eye(4))


def test_bad_datasets_raise_value_error(tmp_path):
    with pytest.raises(ValueError, match="dataset"):
        lfsim.calibrate(tmp_path / "missing")
    with pytest.raises(ValueError):
        lfsim.simulate("no-such-rig", tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_verify_judges_another_trackers_trajectory(calibrated, tmp_path):
    ds, _, _, _ = calibrated
    views = lfsim.truth(ds)["views"]
    # the true trajectory at half scale: Sim(3) alignment recovers it exactly
    with open(tmp_path / "half.tum", "w") as f:
        for v in views:
            T = v["T_world_cam"]
            R = T[:3, :3]
            w = np.sqrt(max(0.0, 1 + np.trace(R))) / 2
            if w < 1e-6:
                pytest.skip("a view's rotation is a half turn; the test's quaternion formula needs w > 0")
            q = [(R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w), w]
            f.write(" ".join(f"{x:.15g}" for x in [v["time_s"], *(0.5 * T[:3, 3]), *q]) + "\n")
    sim3 = lfsim.verify(ds, poses=tmp_path / "half.tum", align="sim3", output_dir=tmp_path / "a")
    t = sim3["verification"]["trajectory"]
    assert t["scale"] == pytest.approx(2.0, abs=1e-9)
    assert t["ate_translation_m"]["max"] < 1e-9
    se3 = lfsim.verify(ds, poses=tmp_path / "half.tum", align="se3", output_dir=tmp_path / "b")
    assert se3["verification"]["trajectory"]["ate_translation_m"]["rmse"] > 1e-3
    with pytest.raises(ValueError, match="align"):
        lfsim.verify(ds, poses=tmp_path / "half.tum", align="affine")
