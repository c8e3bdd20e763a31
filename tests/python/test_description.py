"""Describers from Python: descriptors bit for bit equal to segmap-eval's on the same segments."""
import os

import h5py
import numpy as np
import pytest

import segmap
from conftest import random_segment, run_ok


def dataset_segments(path, n=None):
    with h5py.File(path, "r") as f:
        obs = f["observations"]
        offsets = obs["point_offset"][:]
        points = obs["points"][:]
    count = len(offsets) - 1 if n is None else n
    return [np.ascontiguousarray(points[offsets[i]:offsets[i + 1]], dtype=np.float32) for i in range(count)]


@pytest.fixture(scope="module")
def eval_descriptors(tmp_path_factory, bin_dir, dataset_tiny, tiny_model):
    out = tmp_path_factory.mktemp("eval")
    run_ok([os.path.join(bin_dir, "segmap-eval"), "--data", dataset_tiny, "--baseline", "eigen", "--model",
            f"tiny={tiny_model}", "--set", "write_descriptors=true", "--set", "roc.negatives_per_positive=2",
            "--set", "max_reconstructions=10", "--out", str(out)], env={**os.environ, "SEGMAP_PYTHON": "/nonexistent"})
    return {name: np.load(out / f"descriptors-{name}.npy") for name in ("eigen", "tiny")}


def test_eigen_descriptors_equal_segmap_evals(eval_descriptors, dataset_tiny):
    segments = dataset_segments(dataset_tiny)
    d = segmap.EigenDescriber()
    ours = d.describe([s for s in segments if len(s) >= 3])
    theirs = eval_descriptors["eigen"][[i for i, s in enumerate(segments) if len(s) >= 3]]
    assert ours.dtype == np.float32 and ours.shape == theirs.shape and ours.shape[1] == d.dim
    assert np.array_equal(ours, theirs)  # bit for bit


def test_cnn_descriptors_equal_segmap_evals(eval_descriptors, dataset_tiny, tiny_model):
    segments = dataset_segments(dataset_tiny, 1536)  # whole chunks of 512, as segmap-eval describes
    d = segmap.CnnDescriber(tiny_model)
    assert d.name.startswith("cnn") and d.dim == 16 and d.can_reconstruct and d.can_classify
    # segmap-eval describes in chunks of 512; batches do not change a descriptor.
    ours = np.concatenate([d.describe(segments[i:i + 512]) for i in range(0, len(segments), 512)])
    assert np.array_equal(ours, eval_descriptors["tiny"][:len(segments)])
    # Another batch composition may round differently (oneDNN picks kernels by batch size): equal to float precision.
    np.testing.assert_allclose(d.describe(segments[:7]), ours[:7], rtol=0, atol=1e-5)
    assert np.array_equal(d.describe(segments[:512]), ours[:512])  # the same batches: the same bits


def test_decoder_and_semantic_head(tiny_model, dataset_tiny):
    segments = dataset_segments(dataset_tiny, 20)
    d = segmap.CnnDescriber(tiny_model)
    desc = d.describe(segments)
    decoded = d.reconstruct(segments, desc, threshold=0.0)
    assert len(decoded) == len(segments)
    for seg, pts in zip(segments, decoded):
        assert pts.dtype == np.float32 and pts.shape[1] == 3 and len(pts) > 0
        # Decoded cells lie where the segment is (its bounding box, a voxel of slack).
        lo, hi = seg.min(axis=0) - 1.0, seg.max(axis=0) + 1.0
        assert ((pts >= lo) & (pts <= hi)).all()
    classes = d.classify(desc)
    assert classes.shape == (20,) and set(classes.tolist()) <= {0, 1, 2}
    e = segmap.EigenDescriber()
    assert not e.can_reconstruct and (e.classify(e.describe(segments)) == -1).all()
    with pytest.raises(segmap.ConfigError, match="no decoder"):
        e.reconstruct(segments, e.describe(segments))


def test_wrong_model_file_names_it(tmp_path):
    bad = tmp_path / "model.pt"
    bad.write_bytes(b"not a model")
    with pytest.raises(segmap.InputError, match="model.pt"):
        segmap.CnnDescriber(str(bad))
    with pytest.raises(segmap.InputError, match="missing.pt"):
        segmap.CnnDescriber(str(tmp_path / "missing.pt"))


def test_bad_segments_name_the_argument(rng):
    d = segmap.EigenDescriber()
    good = random_segment(rng)
    with pytest.raises(ValueError, match=r"segments\[1\]: expected an \(N, 3\) float32 array, got an array of shape \(200, 3\) float64"):
        d.describe([good, good.astype(np.float64)])
    with pytest.raises(ValueError, match=r"segments\[0\]: expected an \(N, 3\) float32 array, got an array of shape \(200, 4\)"):
        d.describe([np.zeros((200, 4), np.float32)])
    with pytest.raises(ValueError, match="segments: expected a list"):
        d.describe(good)
    assert d.describe([]).shape == (0, d.dim)


def test_strided_input_is_accepted(rng):
    d = segmap.EigenDescriber()
    seg = random_segment(rng)
    wide = np.zeros((len(seg), 6), np.float32)
    wide[:, ::2] = seg
    assert np.array_equal(d.describe([wide[:, ::2]]), d.describe([seg]))


def test_describer_config(rng):
    seg = random_segment(rng)
    plain = segmap.EigenDescriber(segmap.EigenDescriberConfig(vertical_extent_scale=0.0))
    scaled = segmap.EigenDescriber(segmap.EigenDescriberConfig(vertical_extent_scale=1.0))
    a, b = plain.describe([seg]), scaled.describe([seg])
    assert a.shape == b.shape and not np.array_equal(a, b)
    assert "vertical_extent_scale=1" in scaled.signature
