"""Readers: a drive's scans, labels, poses and times as NumPy arrays, equal to the files; clear errors."""
import gc
import os
import shutil

import numpy as np
import pytest

import segmap


def test_sequence_matches_the_files(sim_tiny):
    seq = segmap.open_kitti(sim_tiny, "00")
    d = os.path.join(sim_tiny, "sequences", "00")
    assert seq.name == "00" and len(seq) == len(os.listdir(os.path.join(d, "velodyne")))
    assert seq.frames.dtype == np.uint64 and list(seq.frames[:3]) == [0, 1, 2]
    assert seq.has_poses and seq.has_times and seq.has_labels
    raw = segmap.read_velodyne_bin(os.path.join(d, "velodyne", "000005.bin"))
    scan = seq.read_scan(5)
    assert scan.points.dtype == np.float32 and scan.points.shape == raw.shape
    # The oracle: the file's bytes as float32 records, finite ones kept.
    direct = np.fromfile(os.path.join(d, "velodyne", "000005.bin"), dtype=np.float32).reshape(-1, 4)
    keep = np.isfinite(direct).all(axis=1)
    np.testing.assert_array_equal(scan.points, direct[keep])
    labels = np.fromfile(os.path.join(d, "labels", "000005.label"), dtype=np.uint32)
    np.testing.assert_array_equal(scan.labels, labels[keep])
    np.testing.assert_array_equal(segmap.read_labels(os.path.join(d, "labels", "000005.label")), labels)
    times = np.loadtxt(os.path.join(d, "times.txt"))
    np.testing.assert_allclose(segmap.read_times(os.path.join(d, "times.txt")), times, rtol=0, atol=1e-12)
    assert seq.time(5) == pytest.approx(times[5], abs=1e-12)


def test_poses_are_the_velodynes(sim_tiny):
    seq = segmap.open_kitti(sim_tiny, "00")
    root = sim_tiny
    cam0 = segmap.read_poses(os.path.join(root, "poses", "00.txt"))
    text = np.loadtxt(os.path.join(root, "poses", "00.txt")).reshape(-1, 3, 4)
    np.testing.assert_allclose(cam0[:, :3, :], text, rtol=0, atol=1e-12)
    Tr = segmap.read_calibration(os.path.join(root, "sequences", "00", "calib.txt"))
    np.testing.assert_array_equal(Tr, seq.calibration)
    # T_w_velo = inv(Tr) * P * Tr
    expected = np.linalg.inv(Tr) @ cam0[7] @ Tr
    np.testing.assert_allclose(seq.pose(7), expected, atol=1e-9)
    np.testing.assert_allclose(seq.poses[7], expected, atol=1e-9)
    assert seq.poses.shape == (len(cam0), 4, 4)


def test_views_keep_their_scan_alive(sim_tiny):
    seq = segmap.open_kitti(sim_tiny, "00")
    scan = seq.read_scan(3)
    pts = scan.points
    copy = np.array(pts)
    assert not pts.flags.writeable and not pts.flags.owndata
    del scan, seq
    gc.collect()
    for _ in range(3):
        segmap.open_kitti(sim_tiny, "00").read_scan(4)  # reuse freed memory, if any was freed
    np.testing.assert_array_equal(pts, copy)
    with pytest.raises(ValueError):
        pts[0, 0] = 1.0


def test_writer_round_trips(tmp_path, rng):
    w = segmap.KittiWriter(str(tmp_path), "07")
    scans = [rng.normal(size=(100 + i, 4)).astype(np.float32) for i in range(3)]
    poses = np.stack([np.eye(4) for _ in range(3)])
    poses[:, 0, 3] = [0.0, 1.0, 2.0]
    for i, s in enumerate(scans):
        w.write_scan(i, s)
        w.write_labels(i, np.arange(len(s), dtype=np.uint32) % 3)
    w.write_poses(poses)
    w.write_times([0.0, 0.1, 0.2])
    w.write_calibration(np.eye(4))
    seq = segmap.open_kitti(str(tmp_path), "07")
    assert len(seq) == 3
    for i, s in enumerate(scans):
        np.testing.assert_array_equal(seq.read_scan(i).points, s)
        np.testing.assert_array_equal(seq.read_scan(i).labels, np.arange(len(s), dtype=np.uint32) % 3)
    np.testing.assert_allclose(seq.poses, poses, atol=1e-12)


def test_open_sequence_reads_a_scan_folder(tmp_path, sim_tiny):
    folder = tmp_path / "scans"
    folder.mkdir()
    src = os.path.join(sim_tiny, "sequences", "00", "velodyne")
    for i in range(4):
        shutil.copy(os.path.join(src, f"{i:06d}.bin"), folder / f"{i:06d}.bin")
    seq = segmap.open_sequence(scans=str(folder))
    assert len(seq) == 4 and not seq.has_poses
    np.testing.assert_array_equal(seq.read_scan(2).points, segmap.open_kitti(sim_tiny).read_scan(2).points)
    with pytest.raises(segmap.ConfigError, match="no scans given"):
        segmap.open_sequence()


def test_missing_and_broken_files_name_the_file(tmp_path, sim_tiny):
    with pytest.raises(segmap.InputError, match="nowhere"):
        segmap.open_kitti(str(tmp_path / "nowhere"), "00")
    dst = tmp_path / "kitti"
    shutil.copytree(sim_tiny, dst, ignore=shutil.ignore_patterns("0000[1-9]*", "000[1-9]*"))
    bin5 = dst / "sequences" / "00" / "velodyne" / "000005.bin"
    if not bin5.exists():
        shutil.copy(os.path.join(sim_tiny, "sequences", "00", "velodyne", "000005.bin"), bin5)
    with open(bin5, "r+b") as f:
        f.truncate(os.path.getsize(bin5) - 3)
    with pytest.raises(segmap.InputError, match=r"000005\.bin.*multiple of 16"):
        segmap.open_kitti(str(dst), "00")
    bad = tmp_path / "bad.bin"
    bad.write_bytes(b"\0" * 17)
    with pytest.raises(segmap.InputError, match="bad.bin"):
        segmap.read_velodyne_bin(str(bad))
    times = tmp_path / "times.txt"
    times.write_text("0.0\n0.2\n0.1\n")
    with pytest.raises(segmap.InputError, match="times must increase"):
        segmap.read_times(str(times))


def test_nonfinite_returns_are_dropped_and_counted(tmp_path, rng):
    pts = rng.normal(size=(50, 4)).astype(np.float32)
    pts[[3, 9], 1] = np.nan
    w = segmap.KittiWriter(str(tmp_path), "00")
    w.write_scan(0, pts)
    w.write_calibration(np.eye(4))
    seq = segmap.open_kitti(str(tmp_path), "00")
    s = seq.read_scan(0)
    assert len(s) == 48 and s.records_in_file == 50 and s.dropped_nonfinite == 2
    problems = seq.scan_problems()
    assert problems["nonfinite_points"] == 2 and problems["scans_with_nonfinite"] == 1
    assert problems["warnings"]


@pytest.mark.parametrize("bad,message", [
    (np.zeros((5, 3), np.float64), r"points: expected an \(N, 4\) or \(N, 3\) float32 array, got an array of shape \(5, 3\) float64"),
    (np.zeros((5, 5), np.float32), r"points: expected .* got an array of shape \(5, 5\) float32"),
    ([[0.0, 0.0, 0.0, 0.0]], r"points: expected .* got a list"),
])
def test_wrong_arrays_name_the_argument(tmp_path, bad, message):
    w = segmap.KittiWriter(str(tmp_path), "00")
    with pytest.raises(ValueError, match=message):
        w.write_scan(0, bad)


def test_poses_must_be_rigid(tmp_path):
    w = segmap.KittiWriter(str(tmp_path), "00")
    p = np.stack([np.eye(4), np.eye(4)])
    p[1, 0, 0] = 2.0
    with pytest.raises(ValueError, match=r"poses\[1\]: .*rigid"):
        w.write_poses(p)
    with pytest.raises(ValueError, match=r"Tr: expected a \(4, 4\) float64"):
        w.write_calibration(np.eye(3))
