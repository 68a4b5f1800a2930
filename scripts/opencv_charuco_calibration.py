#!/usr/bin/env python3
"""OpenCV's own ChArUco calibration on an lfsim dataset, its poses written
as a TUM trajectory for `lfsim verify DATASET --poses FILE`
(docs/calibration.md "Boards"): the same images lfsim calibrates, detected
and calibrated by cv2.aruco alone (detectMarkers, interpolateCornersCharuco,
calibrateCameraCharuco), so that the two calibrations can be judged alike.

  python3 scripts/opencv_charuco_calibration.py DATASET charuco.tum [--unshift]
  lfsim verify DATASET --poses charuco.tum --align se3 -o judged

dataset.json's first ChArUco board is used (OpenCV 4.6 cannot build the
legacy pattern with an even row count: refused). The world frame is the
board's (T_world_board when dataset.json gives it). truth.json is read for
the views' timestamps only. --unshift subtracts the 0.5 px by which OpenCV
4.5.4-4.12's interpolateCornersCharuco moves its corners right and down
(opencv_contrib#3024, opencv#28380).
"""
import json
import sys

import cv2
import numpy as np


def quat_xyzw(R):  # unit quaternion of a rotation matrix (Bar-Itzhack), x y z w
    K = np.array([[R[0, 0] - R[1, 1] - R[2, 2], R[1, 0] + R[0, 1], R[2, 0] + R[0, 2], R[2, 1] - R[1, 2]],
                  [R[1, 0] + R[0, 1], R[1, 1] - R[0, 0] - R[2, 2], R[2, 1] + R[1, 2], R[0, 2] - R[2, 0]],
                  [R[2, 0] + R[0, 2], R[2, 1] + R[1, 2], R[2, 2] - R[0, 0] - R[1, 1], R[1, 0] - R[0, 1]],
                  [R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1], R[0, 0] + R[1, 1] + R[2, 2]]])
    q = np.linalg.eigh(K)[1][:, -1]
    return q if q[3] >= 0 else -q


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    folder, tum, unshift = argv[1], argv[2], "--unshift" in argv[3:]
    ds = json.load(open(f"{folder}/dataset.json"))
    times = {v["name"]: v["time_s"] for v in json.load(open(f"{folder}/truth.json"))["views"]}
    board = next((b for b in ds.get("boards", []) if b["layout"]["type"] == "charuco"), None)
    if board is None:
        sys.exit(f"{folder}/dataset.json: no ChArUco board")
    L = board["layout"]
    if L.get("legacy") and L["squares_y"] % 2 == 0:
        sys.exit("OpenCV 4.6's CharucoBoard_create cannot build the legacy pattern of this board")
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, L["dictionary"]))
    cb = cv2.aruco.CharucoBoard_create(L["squares_x"], L["squares_y"], L["square"], L["marker"], dictionary)
    corners, ids, names, size = [], [], [], None
    for v in ds["views"]:
        img = cv2.imread(f"{folder}/{v['image']}", cv2.IMREAD_GRAYSCALE)
        size = img.shape[::-1]
        mc, mi, _ = cv2.aruco.detectMarkers(img, dictionary)
        if mi is None:
            continue
        n, cc, ci = cv2.aruco.interpolateCornersCharuco(mc, mi, img, cb)
        if n is not None and n >= 6:
            corners.append(cc - 0.5 if unshift else cc)
            ids.append(ci)
            names.append(v["name"])
    rms, K, dist, rvecs, tvecs = cv2.aruco.calibrateCameraCharuco(corners, ids, cb, size, None, None)
    T_world_board = np.array(board.get("T_world_board", np.eye(4)), dtype=float)
    with open(tum, "w") as out:
        for name, r, t in zip(names, rvecs, tvecs):
            T_cam_board = np.eye(4)
            T_cam_board[:3, :3], T_cam_board[:3, 3] = cv2.Rodrigues(r)[0], t.ravel()
            T = T_world_board @ np.linalg.inv(T_cam_board)
            out.write(f"{times[name]:.9f} " + " ".join(f"{x:.12g}" for x in [*T[:3, 3], *quat_xyzw(T[:3, :3])]) + "\n")
    print(f"OpenCV calibrateCameraCharuco: {len(names)} of {len(ds['views'])} views, rms {rms:.4f} px, "
          f"fx {K[0, 0]:.3f} fy {K[1, 1]:.3f} cx {K[0, 2]:.3f} cy {K[1, 2]:.3f}, dist {np.ravel(dist)[:5]}")


if __name__ == "__main__":
    main(sys.argv)
