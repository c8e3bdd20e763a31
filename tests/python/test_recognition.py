"""The segment map from Python: k nearest descriptors against a brute-force oracle, map files."""
import numpy as np
import pytest

import segmap


def filled_map(rng, n=300, dim=8, config=None):
    m = segmap.SegmentMap(dim, config or segmap.SegmentMapConfig(duplicate_distance_m=0.0, descriptor_storage="float"))
    desc = rng.normal(size=(n, dim)).astype(np.float32)
    cent = rng.uniform(-100, 100, size=(n, 3))
    for i in range(n):
        assert m.add(1000 + i, cent[i], desc[i], frame=i, time=0.1 * i) == (True, 0)
    return m, desc, cent


def test_knn_equals_brute_force(rng):
    m, desc, _ = filled_map(rng)
    queries = rng.normal(size=(25, 8)).astype(np.float32)
    slots, dist = m.knn(queries, 10)
    assert slots.shape == (25, 10) and slots.dtype == np.int64 and dist.dtype == np.float32
    for q in range(25):
        d = np.sqrt(((desc.astype(np.float64) - queries[q]) ** 2).sum(axis=1))
        order = np.argsort(d, kind="stable")[:10]
        # The k smallest distances (neighbours whose distances tie within float rounding may swap).
        np.testing.assert_allclose(dist[q], d[order], rtol=1e-5)
        np.testing.assert_allclose(d[slots[q]], d[order], rtol=1e-5)
        assert len(set(slots[q].tolist())) == 10
    assert list(m.ids[slots[0]]) == [1000 + s for s in slots[0]]


def test_int8_map_finds_the_float_neighbours(rng):
    m, desc, _ = filled_map(rng, config=segmap.SegmentMapConfig(duplicate_distance_m=0.0))  # int8, the default
    assert m.config["descriptor_storage"] == "int8"
    queries = rng.normal(size=(40, 8)).astype(np.float32)
    slots, _ = m.knn(queries, 10)
    hits = 0
    for q in range(40):
        d = ((desc.astype(np.float64) - queries[q]) ** 2).sum(axis=1)
        hits += len(set(slots[q].tolist()) & set(np.argsort(d)[:10].tolist()))
    assert hits / 400 > 0.8
    assert np.abs(m.descriptors - desc).max() < 0.05  # decoded codes: within a quantisation step


def test_knn_pads_a_small_map(rng):
    m, _, _ = filled_map(rng, n=3)
    slots, dist = m.knn(rng.normal(size=(2, 8)).astype(np.float32), 5)
    assert (slots[:, 3:] == -1).all() and np.isinf(dist[:, 3:]).all() and (slots[:, :3] >= 0).all()


def test_duplicates_are_replaced_by_larger_segments(rng):
    m = segmap.SegmentMap(4, segmap.SegmentMapConfig(duplicate_distance_m=2.0))
    d = np.ones(4, np.float32)
    small = rng.normal(size=(50, 3)).astype(np.float32)
    large = rng.normal(size=(80, 3)).astype(np.float32)
    assert m.add(1, np.zeros(3), d, points=small) == (True, 0)
    assert m.add(2, np.array([0.5, 0.0, 0.0]), d, points=large) == (True, 1)
    assert len(m) == 1 and m.slots == 2 and list(m.alive) == [False, True]
    assert m.add(3, np.array([1.0, 0.0, 0.0]), d, points=small) == (False, 0)
    assert list(m.within(np.zeros(3), 1.0)) == [1]
    assert m.entry(1)["id"] == 2 and m.entry(1)["num_points"] == 80
    with pytest.raises(IndexError, match="slot 7 is not in the map"):
        m.entry(7)


def test_arguments_are_checked(rng):
    m, _, _ = filled_map(rng, n=5)
    with pytest.raises(ValueError, match=r"queries: expected an \(M, 8\) float32 array"):
        m.knn(np.zeros((2, 7), np.float32), 3)
    with pytest.raises(ValueError, match=r"descriptor: expected a \(dim,\) float32 array"):
        m.add(9, np.zeros(3), np.zeros(9, np.float32))
    with pytest.raises(ValueError, match=r"centroid: expected a \(3,\) float64 array"):
        m.add(9, np.zeros(2), np.zeros(8, np.float32))
    with pytest.raises(segmap.ConfigError, match="duplicate_distance_m"):
        segmap.SegmentMap(8, segmap.SegmentMapConfig({"duplicate_distance_m": -1.0}))


def test_map_files_round_trip(rng, tmp_path):
    m, desc, cent = filled_map(rng, n=50, dim=7)
    eigen = segmap.EigenDescriber()
    assert eigen.dim == 8
    describer = segmap.EigenDescriber(segmap.EigenDescriberConfig({"features": {"vertical_extent": False}}))
    assert describer.dim == 7
    path = tmp_path / "map.segmap"
    poses = np.stack([np.eye(4)] * 3)
    m.save(str(path), describer, scan_poses=poses)
    f = segmap.load_map(str(path))
    assert len(f.map) == 50 and f.producer == "python" and f.scan_poses.shape == (3, 4, 4)
    np.testing.assert_array_equal(f.map.descriptors, desc)
    np.testing.assert_allclose(f.map.centroids, cent, atol=1e-4)  # stored in float
    np.testing.assert_array_equal(f.map.ids, m.ids)
    f.check_describer(describer)
    with pytest.raises(segmap.InputError, match="the map was described by"):
        f.check_describer(eigen, str(path))
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    (tmp_path / "corrupt.segmap").write_bytes(bytes(data))
    with pytest.raises(segmap.InputError, match="corrupt.segmap"):
        segmap.load_map(str(tmp_path / "corrupt.segmap"))
    (tmp_path / "cut.segmap").write_bytes(bytes(data[:100]))
    with pytest.raises(segmap.InputError, match="cut.segmap"):
        segmap.load_map(str(tmp_path / "cut.segmap"))
    (tmp_path / "file").write_text("a file, not a folder")
    with pytest.raises(segmap.OutputError, match="file"):
        m.save(str(tmp_path / "file" / "map.segmap"), describer)
