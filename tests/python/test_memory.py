"""Describing 100 000 segments in a loop from Python does not grow the process."""
import gc

import numpy as np
import pytest

import segmap

SEGMENTS = 100_000
BATCH = 250
LIMIT = 1024 * 1024  # measured: 0 MB of growth for either describer


def rss_bytes():
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) * 1024
    raise AssertionError("no VmRSS in /proc/self/status")


def describe_in_a_loop(describer, rng, segments):
    pool = [rng.normal(size=(int(n), 3)).astype(np.float32) for n in rng.integers(50, 400, size=BATCH)]
    checksum = 0.0
    for _ in range(segments // BATCH):
        d = describer.describe(pool)
        checksum += float(d[0, 0])
    return checksum


@pytest.mark.parametrize("which", ["eigen", "cnn"])
def test_describing_does_not_grow_the_process(which, tiny_model):
    rng = np.random.default_rng(7)
    describer = segmap.CnnDescriber(tiny_model) if which == "cnn" else segmap.EigenDescriber()
    describe_in_a_loop(describer, rng, 10 * BATCH)  # warm-up: allocator pools, oneDNN kernels
    gc.collect()
    before = rss_bytes()
    describe_in_a_loop(describer, rng, SEGMENTS)
    gc.collect()
    growth = rss_bytes() - before
    # 100 000 segments of ~225 points passed through. Keeping each descriptor alone (what a leak of the
    # smallest per-segment object would cost) grows the process by 2 MB or more, which the second loop shows.
    assert growth < LIMIT, f"RSS grew by {growth / 1e6:.1f} MB over {SEGMENTS} descriptions"
    kept, before = [], rss_bytes()
    pool = [rng.normal(size=(200, 3)).astype(np.float32) for _ in range(BATCH)]
    for _ in range(SEGMENTS // BATCH):
        kept.append(describer.describe(pool))
    assert rss_bytes() - before > LIMIT, "the oracle: a leak of one descriptor per segment must show"


def test_scans_and_views_are_freed(sim_tiny):
    seq = segmap.open_kitti(sim_tiny, "00")
    for f in range(20):
        seq.read_scan(f).points.sum()
    gc.collect()
    before = rss_bytes()
    for _ in range(10):
        for f in range(50):
            s = seq.read_scan(f)
            view = s.points
            del s
            view.sum()
    gc.collect()
    assert rss_bytes() - before < LIMIT
