"""The quick demo's map-query (scripts/demo.sh --quick: its CNN, its test drive) from Python equals
segmap-localize's: CTest runs this after demo_quick, with SEGMAP_QUICK_DEMO_OUT set to its output."""
import os
import sys

from conftest import env_path, run_ok
from test_localization import compare_map_query


def test_quick_demo_map_query_equals_segmap_localize(source_dir, tmp_path):
    demo = env_path("SEGMAP_QUICK_DEMO_OUT")
    # demo.sh's map-query stage with --quick: configs/localize/sim.yaml, map_scans=400, the demo's model.
    run_ok([sys.executable, os.path.join(source_dir, "examples", "python", "map_query.py"),
            "--kitti", os.path.join(demo, "sim", "test"), "--config",
            os.path.join(source_dir, "configs", "localize", "sim.yaml"), "--set", "map_scans=400",
            "--model", os.path.join(demo, "runs", "segmap", "model.pt"), "--out", str(tmp_path / "py"), "--no-plot"])
    compare_map_query(os.path.join(demo, "locq"), tmp_path / "py")
