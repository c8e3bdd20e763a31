#!/usr/bin/python3
"""The dataset file is readable from Python with h5py (docs/dataset-format.md), and its
points reconstruct world coordinates with T_world_local. Exit 0 and a 'skipped' line when
h5py is missing."""
import sys

try:
    import h5py
    import numpy as np
except ImportError:
    print("skipped: python3-h5py is not installed")
    sys.exit(0)

f = h5py.File(sys.argv[1], "r")
assert f.attrs["schema_version"] == 1, f.attrs["schema_version"]
off = f["observations/point_offset"][:]
pts = f["observations/points"]
n = len(f["observations/track"])
assert len(off) == n + 1 and off[-1] == pts.shape[0] and pts.shape[1] == 3
T = f["observations/T_world_local"][0].reshape(3, 4)
local = pts[off[0]:off[1]]
world = local @ T[:, :3].T + T[:, 3]
centroid = f["observations/centroid"][0]
assert np.linalg.norm(world.mean(axis=0) - centroid) < 1e-3, (world.mean(axis=0), centroid)
c = f["correspondences"]
assert len(c["a"]) == len(c["b"]) == len(c["jaccard"]) > 0
print("h5py: %d observations, %d points, %d correspondences, %d sequences" %
      (n, pts.shape[0], len(c["a"]), f["sequences"].attrs["count"]))
