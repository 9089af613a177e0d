#!/usr/bin/python3
"""Open3D's RGB-D odometry on a frame list, as the peer of bench/rgbd_bench.cc.

Usage: open3d_rgbd_odometry.py FRAMES.txt OUT_PREFIX

FRAMES.txt (written by rfs_rgbd_bench): a header line
  "fx fy cx cy depth_scale_units_per_m depth_trunc_m"
then one line per frame: "t_seconds rgb_path depth_path". Each consecutive
pair (i-1, i) is registered with o3d.pipelines.odometry.compute_rgbd_odometry
from the identity, with the colour term (Steinbruecker et al. 2011) and the
hybrid term (Park et al. 2017), and the motions are chained. For each
Jacobian, writes OUT_PREFIX-<term>.txt (TUM trajectory, the first camera as
the origin; a failed pair keeps the previous pose) and prints one JSON line
{"term", "frames", "failed", "ms_per_frame"} on stdout. ms_per_frame counts
compute_rgbd_odometry only (images are read and converted before timing).
"""
import json
import sys
import time

import numpy as np
import open3d as o3d


def quaternion(r):
    """Hamilton quaternion (x, y, z, w) of a rotation matrix."""
    t = np.trace(r)
    if t > 0:
        s = np.sqrt(t + 1.0) * 2
        w = 0.25 * s
        x = (r[2, 1] - r[1, 2]) / s
        y = (r[0, 2] - r[2, 0]) / s
        z = (r[1, 0] - r[0, 1]) / s
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2]) * 2
        w = (r[2, 1] - r[1, 2]) / s
        x = 0.25 * s
        y = (r[0, 1] + r[1, 0]) / s
        z = (r[0, 2] + r[2, 0]) / s
    elif r[1, 1] > r[2, 2]:
        s = np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2]) * 2
        w = (r[0, 2] - r[2, 0]) / s
        x = (r[0, 1] + r[1, 0]) / s
        y = 0.25 * s
        z = (r[1, 2] + r[2, 1]) / s
    else:
        s = np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1]) * 2
        w = (r[1, 0] - r[0, 1]) / s
        x = (r[0, 2] + r[2, 0]) / s
        y = (r[1, 2] + r[2, 1]) / s
        z = 0.25 * s
    return x, y, z, w


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(sys.argv[1]) as f:
        header = f.readline().split()
        fx, fy, cx, cy, scale, trunc = map(float, header)
        frames = [line.split() for line in f if line.strip()]
    intrinsic = o3d.camera.PinholeCameraIntrinsic(
        640, 480, fx, fy, cx, cy)
    images = []
    for stamp, rgb_path, depth_path in frames:
        color = o3d.io.read_image(rgb_path)
        depth = o3d.io.read_image(depth_path)
        images.append(o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=scale, depth_trunc=trunc,
            convert_rgb_to_intensity=True))
    option = o3d.pipelines.odometry.OdometryOption()
    terms = {
        "color": o3d.pipelines.odometry.RGBDOdometryJacobianFromColorTerm(),
        "hybrid": o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(),
    }
    for name, jacobian in terms.items():
        pose = np.identity(4)
        poses = [pose]
        failed = 0
        elapsed = 0.0
        for i in range(1, len(images)):
            start = time.perf_counter()
            ok, trans, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
                images[i], images[i - 1], intrinsic, np.identity(4), jacobian,
                option)
            elapsed += time.perf_counter() - start
            if ok:
                pose = pose @ trans
            else:
                failed += 1
            poses.append(pose)
        with open(f"{sys.argv[2]}-{name}.txt", "w") as out:
            for (stamp, _, _), p in zip(frames, poses):
                x, y, z, w = quaternion(p[:3, :3])
                t = p[:3, 3]
                out.write(f"{stamp} {t[0]:.9f} {t[1]:.9f} {t[2]:.9f} "
                          f"{x:.9f} {y:.9f} {z:.9f} {w:.9f}\n")
        print(json.dumps({
            "term": name,
            "frames": len(images),
            "failed": failed,
            "ms_per_frame": 1000 * elapsed / max(1, len(images) - 1),
        }), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
