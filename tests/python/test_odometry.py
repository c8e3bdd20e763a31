"""LiDAR odometry from Python: the same poses as segmap-odometry on the same scans."""
import os

import numpy as np
import pytest

import segmap
from conftest import run_ok

SCANS = 80


def test_poses_equal_segmap_odometrys(sim_tiny, bin_dir, tmp_path):
    run_ok([os.path.join(bin_dir, "segmap-odometry"), "--kitti", sim_tiny, "--sequence", "00", "--max-scans",
            str(SCANS), "--no-plots", "--out", str(tmp_path)])
    seq = segmap.open_kitti(sim_tiny, "00")
    frames = [int(f) for f in seq.frames[:SCANS]]
    config = segmap.OdometryConfig(deskew=seq.needs_deskew)  # as segmap-odometry: de-skew where the scans need it
    odo = segmap.LidarOdometry(config, initial_pose=seq.pose(frames[0]))
    statuses = []
    for f in frames:
        r = odo.process(seq.read_scan(f, labels=False).points, seq.time(f))
        statuses.append(r.status)
        assert np.isfinite(r.pose).all()
    assert statuses[0] == "first" and statuses.count("registered") > SCANS * 0.9
    Tr = seq.calibration
    cam0 = np.array([Tr @ p @ np.linalg.inv(Tr) for p in odo.poses])
    np.testing.assert_allclose(cam0, segmap.read_poses(str(tmp_path / "00.txt")), atol=1e-6)
    truth = np.array([seq.pose(f) for f in frames])
    drift = np.linalg.norm(odo.poses[-1][:3, 3] - truth[-1][:3, 3])
    assert drift < 1.0  # 8 s of the tiny town
    assert odo.stats["scans"] == SCANS


def test_times_must_increase():
    odo = segmap.LidarOdometry()
    pts = np.random.default_rng(0).uniform(-20, 20, size=(2000, 4)).astype(np.float32)
    odo.process(pts, 1.0)
    with pytest.raises(segmap.InputError, match="time"):
        odo.process(pts, 0.5)
    with pytest.raises(ValueError, match=r"point_times: expected a \(N,\) float32 array"):
        odo.process(pts, 2.0, point_times=np.zeros(5, np.float32))
