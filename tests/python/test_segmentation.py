"""The segmentation pipeline from Python: the same tracks as segmap-segment on the same scans."""
import os
import re

import numpy as np
import pytest

import segmap
from conftest import run_ok

SCANS = 60


def python_segmentation(sim_tiny, config, scans=SCANS):
    seq = segmap.open_kitti(sim_tiny, "00")
    pipe = segmap.SegmentationPipeline(config)
    tracks, merges, results = [], 0, []
    for f in seq.frames[:scans]:
        f = int(f)
        scan = seq.read_scan(f, deskew=True)
        r = pipe.process(scan.points, seq.pose(f), seq.time(f), f, scan.labels)
        merges += len(r.merges)
        tracks += r.completed
        results.append(r)
    tracks += pipe.flush()
    return pipe, tracks, merges, results


@pytest.mark.parametrize("config_name", [None, "kitti.yaml"])
def test_tracks_equal_segmap_segments(sim_tiny, bin_dir, source_dir, config_name):
    cmd = [os.path.join(bin_dir, "segmap-segment"), "--kitti", sim_tiny, "--sequence", "00", "--count", str(SCANS),
           "--quiet"]
    config = segmap.SegmentationConfig()
    if config_name:
        path = os.path.join(source_dir, "configs", "segmentation", config_name)
        cmd += ["--config", path]
        config = segmap.SegmentationConfig.from_yaml(path)
    out = run_ok(cmd).stdout
    m = re.search(r"tracks with observations: (\d+), observations: (\d+), merges: (\d+)", out)
    assert m, out
    _, tracks, merges, _ = python_segmentation(sim_tiny, config)
    with_obs = [t for t in tracks if t.observations]
    assert (len(with_obs), sum(len(t.observations) for t in with_obs), merges) == tuple(int(g) for g in m.groups())
    assert len(with_obs) > 5


def test_segments_tracks_and_classes(sim_tiny):
    cfg = segmap.SegmentationConfig({"tracks": {"min_segment_points": 50}})
    seq = segmap.open_kitti(sim_tiny, "00")
    pipe = segmap.SegmentationPipeline(cfg)
    for f in range(20):
        scan = seq.read_scan(f, deskew=True)
        r = pipe.process(scan.points, seq.pose(f), seq.time(f), f, scan.labels)
        assert r.input_points == len(scan) and r.ground_mask.shape == (len(scan),)
        assert 0 < r.ground_points == int(r.ground_mask.sum()) < len(scan)
    segs = pipe.segments()
    assert segs and [s.id for s in segs] == sorted(s.id for s in segs)
    for s in segs:
        assert s.points.dtype == np.float32 and s.points.shape == (len(s), 3) and len(s) >= 50
        # The centroid is the mean of the segment's voxel points.
        np.testing.assert_allclose(s.centroid, s.points.astype(np.float64).mean(axis=0), atol=1e-3)
        assert s.labels.shape == (len(s),)
        ids, counts = np.unique(s.labels & 0xFFFF, return_counts=True)
        assert s.semantic_id == ids[np.argmax(counts)]
        assert s.semantic_class == segmap.segment_class_of(s.semantic_id)
    track = next(pipe.track(s.id) for s in segs if pipe.track(s.id) is not None)
    assert track.observations and all(len(o.points) > 0 for o in track.observations)
    sizes = [len(o.points) for o in track.observations]
    assert sizes == sorted(sizes)
    assert pipe.track(10**9) is None


def test_same_input_same_output(sim_tiny):
    cfg = segmap.SegmentationConfig()
    a = python_segmentation(sim_tiny, cfg, 25)[1]
    b = python_segmentation(sim_tiny, cfg, 25)[1]
    assert [(t.id, len(t.observations), t.end) for t in a] == [(t.id, len(t.observations), t.end) for t in b]
    for ta, tb in zip(a, b):
        for oa, ob in zip(ta.observations, tb.observations):
            assert np.array_equal(oa.points, ob.points)


def test_process_checks_its_arguments():
    pipe = segmap.SegmentationPipeline()
    pts = np.zeros((10, 4), np.float32)
    with pytest.raises(ValueError, match=r"pose: expected a \(4, 4\) float64 rigid transform"):
        pipe.process(pts, np.eye(3))
    with pytest.raises(ValueError, match="labels: 3 labels for 10 points"):
        pipe.process(pts, np.eye(4), labels=np.zeros(3, np.uint32))
    with pytest.raises(ValueError, match="pose: not a rigid transform"):
        pipe.process(pts, np.diag([2.0, 1.0, 1.0, 1.0]))
    r = pipe.process(pts, np.eye(4))
    assert r.frame == 0 and pipe.scans_processed == 1
