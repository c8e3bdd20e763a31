"""SegMap from Python: libsegmap's readers, segmentation, descriptors, segment map, localizer, online
system and LiDAR odometry, with NumPy arrays in and out (docs/python.md).

    import segmap
    seq = segmap.open_kitti("data/kitti", "00")
    scan = seq.read_scan(0)                      # scan.points: (N, 4) float32
    d = segmap.EigenDescriber().describe([p])    # p: (N, 3) float32 -> (1, 7) float32
"""
from ._segmap import *  # noqa: F401,F403
from ._segmap import Error, InputError, ConfigError, OutputError  # noqa: F401

__version__ = "@PROJECT_VERSION@"
