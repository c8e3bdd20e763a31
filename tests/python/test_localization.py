"""Localization from Python: map-query and online runs equal segmap-localize's on the same drive."""
import csv
import os
import sys

import numpy as np
import pytest

import segmap
from conftest import run_ok


def segmap_rows(path, method="segmap"):
    return {int(r["query_frame"]): r for r in csv.DictReader(open(path)) if r.get("method", method) == method}


def summary_line(path, key="segmap"):
    for line in open(path):
        if line.startswith(key + ":"):
            return line.strip()
    raise AssertionError(f"{path}: no '{key}:' line")


def compare_map_query(cpp_dir, py_dir):
    cpp = segmap_rows(os.path.join(cpp_dir, "localizations.csv"))
    py = segmap_rows(os.path.join(py_dir, "localizations.csv"))
    assert cpp.keys() == py.keys() and len(cpp) > 50
    localized = 0
    for f, c in cpp.items():
        p = py[f]
        assert c["localized"] == p["localized"], f"query {f}"
        assert bool(c["x"]) == bool(p["x"]), f"query {f}: an estimate in one run only"
        if c["x"]:
            for k in "xyz":  # segmap-localize prints 4 decimals
                assert abs(float(c[k]) - float(p[k])) <= 0.5e-4 + 1e-9, f"query {f} {k}: {c[k]} vs {p[k]}"
            assert c["inliers"] == p["inliers"]
            assert float(c["error_m"]) == pytest.approx(float(p["error_m"]), abs=1e-5)
        localized += c["localized"] == "1"
    assert localized > 0.5 * len(cpp)
    assert summary_line(os.path.join(cpp_dir, "summary.yaml")) == summary_line(os.path.join(py_dir, "summary.yaml"))


@pytest.mark.parametrize("descriptor", ["eigen", "cnn"])
def test_map_query_equals_segmap_localize(sim_tiny, bin_dir, source_dir, tmp_path, descriptor, tiny_model):
    config = os.path.join(source_dir, "configs", "localize", "sim.yaml")
    model = ["--model", tiny_model] if descriptor == "cnn" else []
    run_ok([os.path.join(bin_dir, "segmap-localize"), "--kitti", sim_tiny, "--sequence", "00", "--config", config,
            "--mode", "map-query", "--set", "map_scans=400", "--save-map", str(tmp_path / "map.segmap"),
            "--out", str(tmp_path / "cpp")] + model, env={**os.environ, "SEGMAP_PYTHON": "/nonexistent"})
    run_ok([sys.executable, os.path.join(source_dir, "examples", "python", "map_query.py"), "--kitti", sim_tiny,
            "--config", config, "--set", "map_scans=400", "--out", str(tmp_path / "py"), "--no-plot"] + model)
    compare_map_query(tmp_path / "cpp", tmp_path / "py")


def test_map_of_the_system_equals_the_saved_map(sim_tiny, bin_dir, source_dir, tmp_path):
    config = os.path.join(source_dir, "configs", "localize", "sim.yaml")
    run_ok([os.path.join(bin_dir, "segmap-localize"), "--kitti", sim_tiny, "--sequence", "00", "--config", config,
            "--mode", "map-query", "--set", "map_scans=120", "--set", "max_scans=125", "--save-map", str(tmp_path / "map.segmap"),
            "--out", str(tmp_path / "cpp")], env={**os.environ, "SEGMAP_PYTHON": "/nonexistent"})
    cfg = segmap.LocalizeConfig.from_yaml(config, ["mode=map-query", "map_scans=120"])
    describer = segmap.EigenDescriber(cfg.eigen)
    system = segmap.System(cfg.system, describer)
    seq = segmap.open_kitti(sim_tiny, "00")
    for f in seq.frames[:120]:
        f = int(f)
        scan = seq.read_scan(f, deskew=True)
        r = system.process(scan.points, seq.pose(f), seq.time(f), f, scan.labels, true_pose=seq.pose(f))
        assert r.role == "map"
    system.finish_map()
    saved = segmap.load_map(str(tmp_path / "map.segmap"))
    saved.check_describer(describer)
    ours = system.map
    alive = ours.alive
    assert len(saved.map) == len(ours) > 20
    np.testing.assert_array_equal(saved.map.ids, ours.ids[alive])
    np.testing.assert_array_equal(saved.map.descriptors, ours.descriptors[alive])
    np.testing.assert_allclose(saved.map.centroids, ours.centroids[alive], atol=1e-6)
    # Saved from Python, the file reads back to the same map.
    ours.save(str(tmp_path / "py.segmap"), describer, scan_poses=np.stack([seq.pose(int(f)) for f in seq.frames[:120]]))
    again = segmap.load_map(str(tmp_path / "py.segmap"))
    np.testing.assert_array_equal(again.map.descriptors, saved.map.descriptors)
    np.testing.assert_allclose(again.scan_poses, saved.scan_poses, atol=1e-12)


def test_online_equals_segmap_localize(sim_tiny, bin_dir, source_dir, tmp_path):
    config = os.path.join(source_dir, "configs", "localize", "sim.yaml")
    odometry = os.path.join(sim_tiny, "odometry", "00.txt")
    run_ok([os.path.join(bin_dir, "segmap-localize"), "--kitti", sim_tiny, "--sequence", "00", "--config", config,
            "--mode", "online", "--odometry", odometry, "--set", "export_map=false", "--out", str(tmp_path / "cpp")],
           env={**os.environ, "SEGMAP_PYTHON": "/nonexistent"})
    cfg = segmap.LocalizeConfig.from_yaml(config, ["mode=online", "export_map=false"])
    seq = segmap.open_kitti(sim_tiny, "00")
    drive = segmap.open_kitti(sim_tiny, "00", segmap.ReaderConfig(poses_file=odometry))
    assert seq.needs_deskew  # the simulated drive's scans are distorted by its motion
    system = segmap.System(cfg.system, segmap.EigenDescriber(cfg.eigen))
    closures = []
    for f in seq.frames:
        f = int(f)
        scan = seq.read_scan(f, motion=drive.revolution_motion(f))  # de-skewed with the odometry's motion
        r = system.process(scan.points, drive.pose(f), seq.time(f), f, scan.labels, true_pose=seq.pose(f))
        assert r.role == "online"
        if r.closure["added"]:
            closures.append((f, r.closure["anchor_frame"], r.localization.inliers, r.closure["T_anchor_node"][:3, 3]))
    system.finish()
    cpp = list(csv.DictReader(open(tmp_path / "cpp" / "localizations.csv")))
    assert len(closures) == len(cpp) > 5
    for (f, anchor, inliers, t), c in zip(closures, cpp):
        assert (f, anchor, inliers) == (int(c["query_frame"]), int(c["anchor_frame"]), int(c["inliers"]))
        np.testing.assert_allclose(t, [float(c["x"]), float(c["y"]), float(c["z"])], atol=0.5e-4 + 1e-9)
    Tr = seq.calibration
    cam0 = np.array([Tr @ p @ np.linalg.inv(Tr) for p in system.poses])
    np.testing.assert_allclose(cam0, segmap.read_poses(str(tmp_path / "cpp" / "poses_optimized.txt")), atol=1e-6)


def test_localizer_against_a_map(sim_tiny):
    cfg = segmap.LocalizeConfig.from_yaml("", [])
    describer = segmap.EigenDescriber()
    seq = segmap.open_kitti(sim_tiny, "00")
    mapper = segmap.Localizer(cfg.localizer, cfg.segmentation, describer)
    m = segmap.SegmentMap(describer.dim)
    for f in range(80):
        scan = seq.read_scan(f)
        mapper.process(scan.points, seq.pose(f), seq.time(f), f, scan.labels)
        for s in mapper.take_completed():
            assert s.descriptor.shape == (describer.dim,) and np.isfinite(s.descriptor).all()
            m.add(s.id, s.centroid, s.descriptor, s.frame, s.time)
    mapper.flush()
    for s in mapper.take_completed():
        m.add(s.id, s.centroid, s.descriptor, s.frame, s.time)
    assert len(m) > 10
    del mapper
    # A second pass over the same scans, placed 5 m off: localized back onto the map.
    offset = np.eye(4)
    offset[0, 3] = 5.0
    query = segmap.Localizer(segmap.LocalizerConfig(), segmap.SegmentationConfig(), describer, source=1)
    result = None
    for f in range(0, 40):
        scan = seq.read_scan(f)
        query.process(scan.points, offset @ seq.pose(f), seq.time(f), f, scan.labels)
        r = query.localize(m)
        if r.accepted:
            result = r
    assert result is not None and result.inliers >= 7
    np.testing.assert_allclose(result.T_map_local[:3, 3], [-5.0, 0.0, 0.0], atol=0.5)
    assert query.describer is describer


def test_the_describer_outlives_python_references(sim_tiny):
    seq = segmap.open_kitti(sim_tiny, "00")
    system = segmap.System(segmap.SystemConfig(mode="online"), segmap.EigenDescriber())  # no other reference
    import gc
    gc.collect()
    for f in range(30):
        scan = seq.read_scan(f)
        system.process(scan.points, seq.pose(f), seq.time(f), f)
    system.finish()
    assert system.scans == 30 and system.poses.shape == (30, 4, 4) and len(system.map) > 0


def test_a_map_read_from_python_keeps_its_owner_alive(sim_tiny, tmp_path):
    seq = segmap.open_kitti(sim_tiny, "00")
    system = segmap.System(segmap.SystemConfig(mode="online"), segmap.EigenDescriber())
    for f in range(40):
        system.process(seq.read_scan(f).points, seq.pose(f), seq.time(f), f)
    system.finish()
    m = system.map
    n, ids, alive = len(m), m.ids.copy(), m.alive.copy()
    del system
    import gc
    gc.collect()
    assert len(m) == n > 0 and np.array_equal(m.ids, ids)  # the system lives as long as its map is held
    m.save(str(tmp_path / "map.segmap"), segmap.EigenDescriber())
    inner = segmap.load_map(str(tmp_path / "map.segmap")).map  # the MapFile is gone, its map is not
    gc.collect()
    assert len(inner) == n and np.array_equal(inner.ids, ids[alive])  # the file holds the live segments
