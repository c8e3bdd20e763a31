"""Fixtures of the segmap Python tests (run by CTest: tests/python/CMakeLists.txt sets the environment).

SEGMAP_BIN_DIR     the C++ programs, whose results the bindings must equal
SEGMAP_SIM_TINY    the tiny simulated drive (CTest fixture sim_tiny)
SEGMAP_DATASET_TINY  its dataset (CTest fixture dataset_tiny)
SEGMAP_SOURCE_DIR  the source tree (configs, examples)
"""
import os
import subprocess
import sys

import numpy as np
import pytest

import segmap


def env_path(name):
    value = os.environ.get(name)
    if not value:
        pytest.skip(f"{name} is not set (CTest sets it: run these tests through ctest -R python)")
    return value


@pytest.fixture(scope="session")
def bin_dir():
    return env_path("SEGMAP_BIN_DIR")


@pytest.fixture(scope="session")
def source_dir():
    return env_path("SEGMAP_SOURCE_DIR")


@pytest.fixture(scope="session")
def sim_tiny():
    path = env_path("SEGMAP_SIM_TINY")
    if not os.path.isdir(os.path.join(path, "sequences", "00")):
        pytest.fail(f"{path}: the tiny simulated drive is missing (CTest fixture simulate_tiny_fixture)")
    return path


@pytest.fixture(scope="session")
def dataset_tiny():
    path = env_path("SEGMAP_DATASET_TINY")
    if not os.path.isfile(path):
        pytest.fail(f"{path}: the tiny dataset is missing (CTest fixture dataset_tiny_fixture)")
    return path


def run(cmd, **kw):
    """Runs a program; returns the CompletedProcess (text output)."""
    return subprocess.run(cmd, capture_output=True, text=True, **kw)


def run_ok(cmd, **kw):
    r = run(cmd, **kw)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} failed ({r.returncode}):\n{r.stdout}\n{r.stderr}"
    return r


@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory, bin_dir, dataset_tiny):
    """A tiny CNN with a decoder and a semantic head, trained for a few steps on the tiny dataset."""
    d = tmp_path_factory.mktemp("tiny-model")
    cfg = d / "tiny.yaml"
    cfg.write_text("preprocessing: {grid_x: 8, grid_y: 8, grid_z: 8}\n"
                   "model: {architecture: custom, conv1_filters: 4, conv2_filters: 8, conv3_filters: 8, fc_size: 32, "
                   "descriptor_size: 16, decoder_channels: 4}\n"
                   "epochs: 1\nmax_batches_per_epoch: 4\nbatch_size: 8\nmax_val_samples: 32\nthreads: 1\nseed: 3\n"
                   "semantic: {epochs: 2}\n")
    run_ok([os.path.join(bin_dir, "segmap-train"), "--config", str(cfg), "--data", dataset_tiny, "--out",
            str(d / "run"), "--no-plot"])
    return str(d / "run" / "model.pt")


def random_segment(rng, n=200, scale=(3.0, 2.0, 1.5)):
    return (rng.normal(size=(n, 3)) * np.asarray(scale)).astype(np.float32)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def pytest_report_header(config):
    return f"segmap {segmap.__version__} from {os.path.dirname(segmap.__file__)}; python {sys.version.split()[0]}"
