"""The examples and the tour of docs/python.md run (on the tiny drive) and write what they promise."""
import csv
import os
import re
import sys

from conftest import run_ok


def test_docs_tour_runs(source_dir, sim_tiny, tmp_path):
    text = open(os.path.join(source_dir, "docs", "python.md")).read()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1).replace('"demo-out/sim/test"', repr(sim_tiny))
    script = tmp_path / "tour.py"
    script.write_text(code + "\nassert slots.shape == (5, 10) and len(segments) > 5\n")
    run_ok([sys.executable, str(script)], cwd=source_dir)


def test_describe_neighbours(source_dir, sim_tiny, tmp_path):
    run_ok([sys.executable, os.path.join(source_dir, "examples", "python", "describe_neighbours.py"), "--kitti",
            sim_tiny, "--scans", "20", "--k", "3", "--queries", "2", "--out", str(tmp_path)])
    rows = list(csv.DictReader(open(tmp_path / "neighbours.csv")))
    assert len(rows) == 6 and {r["rank"] for r in rows} == {"1", "2", "3"}
    assert os.path.getsize(tmp_path / "neighbours.png") > 10000


def test_segments_open3d(source_dir, sim_tiny, tmp_path):
    r = run_ok([sys.executable, os.path.join(source_dir, "examples", "python", "segments_open3d.py"), "--kitti",
                sim_tiny, "--scans", "10", "--out", str(tmp_path)])
    assert "renderer:" in r.stderr
    assert os.path.getsize(tmp_path / "segments.png") > 10000
    import open3d
    cloud = open3d.io.read_point_cloud(str(tmp_path / "segments.ply"))
    assert len(cloud.points) > 1000 and cloud.has_colors()
