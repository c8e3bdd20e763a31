"""Imports segmap from wherever PYTHONPATH points (the install test's prefix) and describes one segment."""
import numpy as np

import segmap

d = segmap.EigenDescriber().describe([np.random.default_rng(0).normal(size=(100, 3)).astype(np.float32)])
print(segmap.__file__, d.shape)
