#!/usr/bin/env python3
"""SUBVO's ground truth against the images alone: the crawler's step between consecutive frames
and its heading, measured from the floor, compared with the published truth (docs/SLAM.md, SUBVO).

The floor is a plane seen from a known height (the data's README: the camera sits ~0.32 m above
it). SIFT matches in the lower half of each pair of frames, undistorted with the estimated
calibration, give the floor's homography H = R + t n^T / d in normalised coordinates; its
decomposition (the solution whose normal is the floor's, the camera tilted down) gives t / d, so
|t| in metres needs no SLAM and no truth. Over 1 s steps it agrees with the truth (a check on the
height and the calibration); across the gaps it says how far the crawler really went.

Heading: the floor's square tiles are a lattice fixed in the pool, so their direction in a
bird's-eye view of each frame (the floor re-projected from the tilted camera) is the camera's
heading modulo 90 deg, with no drift (only where the floor's homography holds over the whole
view: walls and the pool's cove would pull it). Over each straight leg of the truth it gives how
far the crawler really turned, and at each corner the turn (modulo 90 deg, the multiple taken
nearest the homographies' summed turns); the homography's translation against the heading says
whether the crawler moves where it points. A path dead-reckoned from these alone (the floor's
steps, the lattice's headings) is compared with the truth. With a trajectory (TUM, T_world_cam, such as egoexo-slam's --out), its camera
heading about the normal of its path's plane is compared too.

Needs Debian's python3-opencv and python3-numpy. Usage:
    scripts/subvo_floor_steps.py [../shared/data/subvo [TRAJ]]
"""
import sys
import warnings

import cv2
import numpy as np

HEIGHT_M = 0.32        # camera above the floor (the data's README: ~12.8 tile pitches)
TILT_DEG = 16.6        # camera pitched down (the data's README)
MIN_INLIERS = 40       # a step is reported only with this many homography inliers
MASK = (0, 0, 360, 40)  # the burnt-in date and time, x, y, w, h
BIRD_M = (-0.5, 0.5, 0.55, 1.3)  # bird's-eye window on the floor: x right, z ahead, metres
BIRD_PX_M = 0.002      # bird's-eye pixel, metres
MIN_LATTICE = 0.15     # lattice strength below which a frame's heading is not used
MIN_FLOOR = 0.9        # fraction of the bird's-eye view that must be flat floor for a heading
# The truth's straight runs (frames; its direction of travel steady within a few degrees): the
# first leg, the second in two parts either side of the truth's kink at frames 102-106, the third
# until the pool's wall fills the view (frame 203). Between them: the corners.
LEGS = ((3, 65), (92, 101), (107, 127), (163, 203))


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


def bird_eye_map(K, D, tilt):
    """Pixel maps from a bird's-eye view of the floor (columns: x right, rows: z ahead, far at the
    top) into the distorted image, the camera pitched down by tilt (radians), no roll."""
    x0, x1, z0, z1 = BIRD_M
    x, z = np.meshgrid(np.arange(x0, x1, BIRD_PX_M), np.arange(z0, z1, BIRD_PX_M)[::-1])
    p_level = np.stack([x.ravel(), np.full(x.size, HEIGHT_M), z.ravel()], 1)  # y down
    c, s = np.cos(tilt), np.sin(tilt)
    R_cam_level = np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    uv, _ = cv2.projectPoints(p_level @ R_cam_level.T, np.zeros(3), np.zeros(3), K, D)
    uv = uv.reshape(x.shape + (2,)).astype(np.float32)
    inside = (uv[..., 0] > 5) & (uv[..., 0] < 1275) & (uv[..., 1] > 45) & (uv[..., 1] < 715)
    return uv, cv2.erode(inside.astype(np.float32), np.ones((7, 7)))


def lattice_heading(bgr, uv, inside, floor_points):
    """The tiles' direction in the bird's-eye view, deg modulo 90 (counter-clockwise seen from
    above, so it grows as the camera turns left), and its strength in [0, 1]; nan and 0 unless the
    convex hull of floor_points (pixels where the floor's homography holds) covers MIN_FLOOR of the
    view: a wall's tiles, or the pool's cove, re-projected as if they were flat floor would pull
    the direction. The grout is beige and the tiles blue: (R+G)/2 - B separates them."""
    hull = np.zeros(bgr.shape[:2], np.float32)
    if len(floor_points) >= 3:
        cv2.fillConvexPoly(hull, cv2.convexHull(floor_points.astype(np.int32)), 1.0)
    floor = inside * cv2.remap(hull, uv[..., 0], uv[..., 1], cv2.INTER_NEAREST)
    if floor.sum() < MIN_FLOOR * inside.sum():
        return float("nan"), 0.0
    g = (bgr[..., 2].astype(np.float32) + bgr[..., 1]) / 2 - bgr[..., 0]
    bird = cv2.GaussianBlur(cv2.remap(g, uv[..., 0], uv[..., 1], cv2.INTER_LINEAR), (0, 0), 1.5)
    gx, gy = cv2.Sobel(bird, cv2.CV_32F, 1, 0), cv2.Sobel(bird, cv2.CV_32F, 0, 1)
    w = (gx ** 2 + gy ** 2) * inside
    z = (w * np.exp(4j * np.arctan2(gy, gx))).sum()  # 4 theta: a square lattice's four sides agree
    return float(np.degrees(np.angle(z)) / 4), float(abs(z) / max(w.sum(), 1e-9))


def unwrap_deg(a, period):
    out = np.array(a, float)
    for i in range(1, len(out)):
        out[i] = out[i - 1] + (out[i] - out[i - 1] + period / 2) % period - period / 2
    return out


def trajectory_on_floor(path, t):
    """Per frame (nan without a pose): the camera's heading, deg counter-clockwise seen from above,
    about the normal of the plane of the trajectory's camera centres (the floor's), down being the
    side the cameras' y axes point to; and its centre in that plane (N x 2, the same sense)."""
    rows = np.loadtxt(path, comments="#", ndmin=2)
    centres, q = rows[:, 1:4], rows[:, 4:8] / np.linalg.norm(rows[:, 4:8], axis=1, keepdims=True)
    x, y, z, w = q.T
    R = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1),
                  np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1),
                  np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)],
                 1)  # R_world_cam, rows of the matrix stacked on axis 1
    down = np.linalg.svd(centres - centres.mean(0))[2][2]
    if down @ R[:, :, 1].mean(0) < 0:
        down = -down
    e1 = np.cross(down, [1.0, 0, 0]) if abs(down[0]) < 0.9 else np.cross(down, [0, 1.0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e1, down)  # (e1, down, e2) right-handed, like the camera's (x, y, z)
    forward = R[:, :, 2]
    yaw = np.degrees(np.arctan2(forward @ e2, forward @ e1))
    heading, xy = np.full(len(t), np.nan), np.full((len(t), 2), np.nan)
    for ts, a, c in zip(rows[:, 0], yaw, centres):
        i = int(np.argmin(np.abs(t - ts)))
        if abs(t[i] - ts) < 0.5:
            heading[i], xy[i] = a, (c @ e1, c @ e2)
    return heading, xy


def main():
    warnings.simplefilter("ignore", RuntimeWarning)  # medians of frames without a pose are nan
    root = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/subvo"
    trajectory = sys.argv[2] if len(sys.argv) > 2 else None
    rows = [l.split() for l in open(root + "/rgb.txt") if not l.startswith("#")]
    t = np.array([float(r[0]) for r in rows])
    files = [root + "/" + r[1] for r in rows]
    truth = np.loadtxt(root + "/groundtruth_positions.txt", comments="#")[:, [1, 3]]
    K, D = read_calibration(root + "/calibration_estimated.yaml")
    tilt = np.radians(TILT_DEG)
    n_floor = np.array([0, np.cos(tilt), np.sin(tilt)])  # camera frame, y down: the floor below
    sift = cv2.SIFT_create(3000)
    matcher = cv2.BFMatcher()
    uv, inside = bird_eye_map(K, D, tilt)
    lattice = np.full((len(files), 2), np.nan)  # heading deg modulo 90, strength
    crab = np.full(len(files), np.nan)  # travel from the frame before, deg right of the heading
    turn = np.full(len(files), np.nan)  # heading change from the frame before, deg (as the lattice)
    steps = np.full((len(files), 2), np.nan)  # the floor's step from the frame before, m; inliers

    def features(i):
        bgr = cv2.imread(files[i], cv2.IMREAD_COLOR)
        if bgr is None:
            sys.exit("cannot read " + files[i])
        image = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
        mask = np.full(image.shape, 255, np.uint8)
        x, y, w, h = MASK
        mask[y:y + h, x:x + w] = 0
        return (bgr,) + sift.detectAndCompute(image, mask)

    print("frame  dt_s  image_step_cm  inliers  truth_step_cm")
    ones, gaps = [], []
    gap_steps = {}  # frame -> the floor's step from the frame before, cm, across a gap
    previous = features(0)
    for i in range(1, len(files)):
        current = features(i)
        (bgr0, k0, d0), (bgr1, k1, d1) = previous, current
        good = [a for a, b in matcher.knnMatch(d0, d1, k=2) if a.distance < 0.75 * b.distance]
        p0 = np.float32([k0[m.queryIdx].pt for m in good])
        p1 = np.float32([k1[m.trainIdx].pt for m in good])
        floor = p0[:, 1] > 380 if len(good) else np.zeros(0, bool)
        step_cm, inliers = float("nan"), 0
        if floor.sum() >= 10:
            u0 = cv2.undistortPoints(p0[floor].reshape(-1, 1, 2), K, D).reshape(-1, 2)
            u1 = cv2.undistortPoints(p1[floor].reshape(-1, 1, 2), K, D).reshape(-1, 2)
            H, inlier = cv2.findHomography(u0, u1, cv2.RANSAC, 2.0 / K[0, 0])
            if H is not None:
                inliers = int(inlier.sum())
                # The floor in the whole image: every match the floor's homography explains.
                a0 = cv2.undistortPoints(p0.reshape(-1, 1, 2), K, D)
                a1 = cv2.undistortPoints(p1.reshape(-1, 1, 2), K, D).reshape(-1, 2)
                on = np.linalg.norm(cv2.perspectiveTransform(a0, H).reshape(-1, 2) - a1, axis=1) \
                    < 2.0 / K[0, 0]
                if i == 1:
                    lattice[0] = lattice_heading(bgr0, uv, inside, p0[on])
                lattice[i] = lattice_heading(bgr1, uv, inside, p1[on])
                _, Rs, ts, ns = cv2.decomposeHomographyMat(H, np.eye(3))
                best = max(range(len(ns)), key=lambda k: float(ns[k].ravel() @ n_floor))
                step_cm = 100 * HEIGHT_M * float(np.linalg.norm(ts[best]))
                # x1 = R x0 + t: the new centre in the old camera's frame is -R^T t; its direction
                # on the floor against the old camera's heading (z projected onto the floor).
                n = ns[best].ravel()
                c1 = -Rs[best].T @ ts[best].ravel()
                ahead = np.array([0, 0, 1.0]) - n * n[2]
                right = np.cross(n, ahead / np.linalg.norm(ahead))
                if step_cm > 1.0:
                    crab[i] = np.degrees(np.arctan2(c1 @ right, c1 @ ahead))
                # The camera's rotation R^T about the floor's up (-n): counter-clockwise seen from
                # above is positive, as the lattice's heading; Rodrigues(R^T) = -Rodrigues(R).
                if inliers >= MIN_INLIERS:
                    turn[i] = np.degrees(float(cv2.Rodrigues(Rs[best])[0].ravel() @ n))
        truth_cm = 100 * float(np.linalg.norm(truth[i] - truth[i - 1]))
        dt = t[i] - t[i - 1]
        if inliers >= MIN_INLIERS:
            (ones if dt <= 1.5 else gaps).append((dt, step_cm, truth_cm))
            if dt > 1.5:
                gap_steps[i] = step_cm
        if dt > 1.5:
            print("%5d  %4.0f  %13.1f  %7d  %13.1f" % (i, dt, step_cm, inliers, truth_cm))
        steps[i] = (step_cm / 100, inliers)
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
    slam_heading, slam_xy = trajectory_on_floor(trajectory, t) if trajectory else (None, None)
    sense = report_headings(t, truth, lattice, crab, turn, slam_heading)
    path = floor_trajectory(lattice, turn, crab, steps)
    print("a path from the images alone (the floor's steps, the lattice's headings; %.2f m), "
          "against the truth (one Sim(2) over the path): RMSE %.3f m"
          % (np.linalg.norm(np.diff(path, axis=0), axis=1).sum(),
             similarity_rmse(path * [1, sense], truth)))
    if trajectory:
        has = ~np.isnan(slam_xy[:, 0])
        print("the trajectory (%d poses), one Sim(2) each: against the truth RMSE %.3f m, against "
              "the path from the images %.3f m" % (has.sum(), similarity_rmse(
                  slam_xy[has] * [1, sense], truth[has]), similarity_rmse(slam_xy[has], path[has])))


def floor_trajectory(lattice, turn, crab, steps):
    """Dead reckoning on the floor from the images alone: each frame's heading is the lattice's
    (the multiple of 90 deg nearest the last heading plus the homography's turn) where the lattice
    is strong, else the last heading plus that turn; each step is the floor's, in the direction of
    the heading plus the travel's angle to it (the crab). No step where the homography had too few
    inliers. Returns N x 2 positions in the images' top view (counter-clockwise headings)."""
    heading = np.zeros(len(steps))
    position = np.zeros((len(steps), 2))
    heading[0] = lattice[0, 0] if lattice[0, 1] >= MIN_LATTICE else 0.0
    for i in range(1, len(steps)):
        predicted = heading[i - 1] + (0 if np.isnan(turn[i]) else turn[i])
        if lattice[i, 1] >= MIN_LATTICE:
            heading[i] = lattice[i, 0] + 90 * np.round((predicted - lattice[i, 0]) / 90)
        else:
            heading[i] = predicted
        step_m, inliers = steps[i]
        moved = 0.0 if np.isnan(step_m) or inliers < MIN_INLIERS else step_m
        a = np.radians(heading[i - 1] - (0 if np.isnan(crab[i]) else crab[i]))  # crab: to the right
        position[i] = position[i - 1] + moved * np.array([np.cos(a), np.sin(a)])
    return position


def report_headings(t, truth, lattice, crab, turn, slam):
    """Turns over the truth's straight legs and between them: the lattice's, the truth's direction
    of travel, the homographies' summed turns and the trajectory's (if given), each between the
    same frames (the first and last 5 of a leg with a lattice heading). Returns the sense (1 or
    -1) in which the truth's X-Z plane matches the images' top view."""
    ok = lattice[:, 1] >= MIN_LATTICE
    heading = np.full(len(t), np.nan)
    heading[ok] = unwrap_deg(lattice[ok, 0], 90)  # within a leg the lattice turns < 45 deg/frame
    firsts = lambda lo, hi: [i for i in range(lo, hi + 1) if ok[i]][:5]
    lasts = lambda lo, hi: [i for i in range(lo, hi + 1) if ok[i]][-5:]
    change = lambda x, before, after: np.nanmedian(x[after]) - np.nanmedian(x[before])
    wrap = lambda deg: (deg + 180) % 360 - 180
    d = np.diff(truth, axis=0)

    def travel(sense):  # at frame i: the truth's direction from frame i-1, deg, unwrapped
        a = unwrap_deg(np.degrees(np.arctan2(sense * d[:, 1], d[:, 0])), 360)
        return np.concatenate([[a[0]], a])

    legs = [(lo, hi, firsts(lo, hi), lasts(lo, hi)) for lo, hi in LEGS]
    corners = [(l0[1], l1[0], l0[3], l1[2]) for l0, l1 in zip(legs, legs[1:])]
    summed = lambda before, after: np.nansum(turn[int(np.median(before)) + 1:
                                                   int(np.median(after)) + 1])
    # The truth's X-Z axes seen from above may be mirrored against the images' sense: take the
    # sense in which its large turns agree with the homographies'.
    agree = lambda sense: sum(np.sign(change(travel(sense), b, a)) == np.sign(summed(b, a))
                              for _, _, b, a in corners if abs(summed(b, a)) > 45)
    sense = 1 if agree(1) >= agree(-1) else -1
    print("the truth's X-Z plane is %s against the images' top view (the sense of its turns)"
          % ("as is" if sense == 1 else "mirrored"))
    travel = travel(sense)
    slam = np.full(len(t), np.nan) if slam is None else slam
    print("turns, deg counter-clockwise seen from above, between the first and last 5 frames with"
          " a lattice heading; leg (frames): truth, lattice, trajectory; travel right of the"
          " heading: median, median absolute deviation")
    total = np.zeros(3)  # truth, lattice, trajectory: the legs' turns and the corners' summed
    for lo, hi, before, after in legs:
        c = crab[lo + 1:hi + 1]
        c = c[~np.isnan(c)]
        turns = [change(x, before, after) for x in (travel, heading, slam)]
        total += turns
        print("  leg %3d-%-3d (%3d-%-3d)  %6.1f  %6.1f  %6.1f   %5.1f  %4.1f" % (
            lo, hi, np.median(before), np.median(after), *turns, np.median(c),
            np.median(np.abs(c - np.median(c)))))
    print("between legs (frames): truth, homographies summed, lattice (the multiple of 90 nearest"
          " the homographies'), trajectory")
    for a, b, before, after in corners:
        l_turn = change(heading, before, after)
        l_turn += 90 * np.round((summed(before, after) - l_turn) / 90)
        turns = [wrap(change(travel, before, after)), l_turn, wrap(change(slam, before, after))]
        total += turns
        print("  %3d-%-3d (%3d-%-3d)  %6.1f  %6.1f  %6.1f  %6.1f" % (
            a, b, np.median(before), np.median(after), turns[0], summed(before, after), *turns[1:]))
    print("first leg's start to last leg's end: truth %.1f, lattice %.1f, trajectory %.1f" % tuple(total))
    return sense


if __name__ == "__main__":
    main()
