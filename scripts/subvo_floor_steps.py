#!/usr/bin/env python3
"""SUBVO's ground truth against the images alone: the crawler's step between consecutive frames
measured from the floor, compared with the published truth's step (docs/SLAM.md, SUBVO).

The floor is a plane seen from a known height (the data's README: the camera sits ~0.32 m above
it). SIFT matches in the lower half of each pair of frames, undistorted with the estimated
calibration, give the floor's homography H = R + t n^T / d in normalised coordinates; its
decomposition (the solution whose normal is the floor's, the camera tilted down) gives t / d, so
|t| in metres needs no SLAM and no truth. Over 1 s steps it agrees with the truth (a check on the
height and the calibration); across the gaps it says how far the crawler really went.

Needs Debian's python3-opencv and python3-numpy. Usage:
    scripts/subvo_floor_steps.py [../shared/data/subvo]
"""
import sys

import cv2
import numpy as np

HEIGHT_M = 0.32        # camera above the floor (the data's README: ~12.8 tile pitches)
TILT_DEG = 16.6        # camera pitched down (the data's README)
MIN_INLIERS = 40       # a step is reported only with this many homography inliers
MASK = (0, 0, 360, 40)  # the burnt-in date and time, x, y, w, h


def read_calibration(path):
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_READ)
    get = lambda k: fs.getNode("Camera." + k).real()
    K = np.array([[get("fx"), 0, get("cx")], [0, get("fy"), get("cy")], [0, 0, 1]])
    D = np.array([get("k1"), get("k2"), get("p1"), get("p2"), get("k3")])
    return K, D


def similarity_rmse(x, y):
    """RMSE of x against y (N x 2) after the least-squares similarity y ~ s R x + t (Umeyama)."""
    mx, my = x.mean(0), y.mean(0)
    xc, yc = x - mx, y - my
    u, d, vt = np.linalg.svd(yc.T @ xc / len(x))
    sign = np.eye(2)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[1, 1] = -1
    r = u @ sign @ vt
    s = np.trace(np.diag(d) @ sign) / ((xc ** 2).sum() / len(x))
    err = (s * (r @ xc.T)).T + my - y
    return float(np.sqrt((err ** 2).sum(1).mean()))


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/subvo"
    rows = [l.split() for l in open(root + "/rgb.txt") if not l.startswith("#")]
    t = np.array([float(r[0]) for r in rows])
    files = [root + "/" + r[1] for r in rows]
    truth = np.loadtxt(root + "/groundtruth_positions.txt", comments="#")[:, [1, 3]]
    K, D = read_calibration(root + "/calibration_estimated.yaml")
    tilt = np.radians(TILT_DEG)
    n_floor = np.array([0, np.cos(tilt), np.sin(tilt)])  # camera frame, y down: the floor below
    sift = cv2.SIFT_create(3000)
    matcher = cv2.BFMatcher()

    def features(i):
        image = cv2.imread(files[i], cv2.IMREAD_GRAYSCALE)
        if image is None:
            sys.exit("cannot read " + files[i])
        mask = np.full(image.shape, 255, np.uint8)
        x, y, w, h = MASK
        mask[y:y + h, x:x + w] = 0
        return sift.detectAndCompute(image, mask)

    print("frame  dt_s  image_step_cm  inliers  truth_step_cm")
    ones, gaps = [], []
    gap_steps = {}  # frame -> the floor's step from the frame before, cm, across a gap
    previous = features(0)
    for i in range(1, len(files)):
        current = features(i)
        (k0, d0), (k1, d1) = previous, current
        good = [a for a, b in matcher.knnMatch(d0, d1, k=2) if a.distance < 0.75 * b.distance]
        p0 = np.float32([k0[m.queryIdx].pt for m in good])
        p1 = np.float32([k1[m.trainIdx].pt for m in good])
        floor = p0[:, 1] > 380 if len(good) else np.zeros(0, bool)
        step_cm, inliers = float("nan"), 0
        if floor.sum() >= 10:
            u0 = cv2.undistortPoints(p0[floor].reshape(-1, 1, 2), K, D).reshape(-1, 2)
            u1 = cv2.undistortPoints(p1[floor].reshape(-1, 1, 2), K, D).reshape(-1, 2)
            H, mask = cv2.findHomography(u0, u1, cv2.RANSAC, 2.0 / K[0, 0])
            if H is not None:
                inliers = int(mask.sum())
                _, _, ts, ns = cv2.decomposeHomographyMat(H, np.eye(3))
                best = max(range(len(ns)), key=lambda k: float(ns[k].ravel() @ n_floor))
                step_cm = 100 * HEIGHT_M * float(np.linalg.norm(ts[best]))
        truth_cm = 100 * float(np.linalg.norm(truth[i] - truth[i - 1]))
        dt = t[i] - t[i - 1]
        if inliers >= MIN_INLIERS:
            (ones if dt <= 1.5 else gaps).append((dt, step_cm, truth_cm))
            if dt > 1.5:
                gap_steps[i] = step_cm
        if dt > 1.5:
            print("%5d  %4.0f  %13.1f  %7d  %13.1f" % (i, dt, step_cm, inliers, truth_cm))
        previous = current
    ones, gaps = np.array(ones), np.array(gaps)
    print("1 s steps with >= %d inliers: %d; median image step %.2f cm, truth %.2f cm"
          % (MIN_INLIERS, len(ones), np.median(ones[:, 1]), np.median(ones[:, 2])))
    short = gaps[gaps[:, 0] <= 5]
    print("gaps of 2-5 s: %d; median image step %.1f cm, truth %.1f cm"
          % (len(short), np.median(short[:, 1]), np.median(short[:, 2])))
    # The truth itself with its steps across the gaps replaced by the floor's (where the floor
    # gave one), against the truth, one similarity over the whole path: what a trajectory that is
    # right across the gaps scores against this truth.
    deltas = np.diff(truth, axis=0)
    lengths = np.linalg.norm(deltas, axis=1)
    new_len = lengths.copy()
    for i, step_cm in gap_steps.items():
        new_len[i - 1] = step_cm / 100
    unit = deltas / np.maximum(lengths, 1e-12)[:, None]
    corrected = np.vstack([truth[:1], truth[0] + np.cumsum(unit * new_len[:, None], axis=0)])
    print("the truth with the floor's steps across %d gaps, against the truth (one Sim(2) over the"
          " path): RMSE %.3f m" % (len(gap_steps), similarity_rmse(corrected, truth)))


if __name__ == "__main__":
    main()
