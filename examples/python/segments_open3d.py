#!/usr/bin/env python3
"""The segments of a drive's local map in Open3D, coloured by semantic class.

Runs the segmentation pipeline over the first N scans of a drive (placed with its poses) and shows the
segments of the local map after the last one, coloured as the library colours classes (other green, vehicle
red, building blue, unknown grey: segment_class_colour in libsegmap). Writes OUT/segments.ply (the coloured
points, world frame, through open3d.io.write_point_cloud) and OUT/segments.png, rendered by the first of these
that works here (stderr says which):

  1. open3d.visualization.rendering.OffscreenRenderer (needs EGL or OSMesa: headless Filament);
  2. open3d.visualization.Visualizer with an invisible window + capture_screen_float_buffer (needs a display);
  3. matplotlib (Agg) from the Open3D cloud's points and colours (always works).

With --show and a DISPLAY it also opens an Open3D window (close it to end); without a DISPLAY --show is
ignored with a note.

    PYTHONPATH=build/python /usr/bin/python3 examples/python/segments_open3d.py \\
        --kitti demo-out/sim/test --sequence 00 --scans 20 --out /tmp/segments
"""
import argparse
import os
import re
import sys
import time

import numpy as np

import segmap
from example_support import load_segmentation_config, progress

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DEFAULT_CONFIG = os.path.join(REPO, "configs", "segmentation", "kitti.yaml")

WIDTH, HEIGHT = 1280, 800
RENDERERS = ("offscreen", "visualizer", "matplotlib")


class RenderFailed(Exception):
    pass


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--kitti", required=True, help="KITTI odometry folder with poses (segmap-simulate writes one)")
    ap.add_argument("--sequence", default="00")
    ap.add_argument("--scans", type=int, default=20, help="segment the first N scans (default 20)")
    ap.add_argument("--config", default=DEFAULT_CONFIG,
                    help="segmentation config (configs/segmentation/*.yaml) or a segmap-localize config "
                         "(configs/localize/*.yaml: its segmentation section); default %(default)s, the "
                         "segmentation configs/localize/sim.yaml also uses")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a segmentation config key (e.g. tracks.min_segment_points=200)")
    ap.add_argument("--show", action="store_true", help="also open an Open3D window (needs a DISPLAY)")
    ap.add_argument("--renderer", choices=("auto",) + RENDERERS, default="auto",
                    help="renderer of segments.png: the first that works (auto, default) or only this one")
    ap.add_argument("--out", required=True, help="output folder")
    args = ap.parse_args()
    if args.scans < 1:
        sys.exit("segments_open3d.py: --scans must be at least 1")

    import open3d as o3d

    seg_cfg = load_segmentation_config(args.config, args.set)
    seq = segmap.open_kitti(args.kitti, args.sequence)
    if not seq.has_poses:
        sys.exit(f"segments_open3d.py: {args.kitti} sequence {args.sequence} has no poses to place the scans")
    frames = [int(f) for f in seq.frames[:args.scans]]
    if not frames:
        sys.exit(f"segments_open3d.py: no scans in {seq.directory}")

    pipeline = segmap.SegmentationPipeline(seg_cfg)
    t0 = time.time()
    for i, f in enumerate(frames):
        scan = seq.read_scan(f, deskew=True)
        pipeline.process(scan.points, seq.pose(f), seq.time(f), f, scan.labels if seq.has_labels else None)
        progress("segmentation", i + 1, len(frames), t0)
    segments = pipeline.segments()
    if not segments:
        sys.exit("segments_open3d.py: no segments after these scans; segment more scans (--scans)")

    points = np.concatenate([s.points for s in segments]).astype(np.float64)
    classes = np.concatenate([np.full(len(s), s.semantic_class, dtype=np.int64) for s in segments])
    colours = np.array([segmap.segment_class_colour(int(c)) for c in classes], dtype=np.float64) / 255.0
    counts = {c: int(sum(1 for s in segments if s.semantic_class == c)) for c in (0, 1, 2, -1)}
    summary = ", ".join(f"{n} {segmap.segment_class_name(c)}" for c, n in counts.items() if n)
    print(f"{len(segments)} segments ({summary}), {len(points)} points after frame {frames[-1]}", file=sys.stderr)

    pcd = o3d.geometry.PointCloud()
    pcd.points = o3d.utility.Vector3dVector(points)
    pcd.colors = o3d.utility.Vector3dVector(colours)

    os.makedirs(args.out, exist_ok=True)
    ply = os.path.join(args.out, "segments.ply")
    tmp_ply = os.path.join(args.out, "segments.tmp.ply")  # Open3D picks the format by the extension
    if not o3d.io.write_point_cloud(tmp_ply, pcd):
        sys.exit(f"segments_open3d.py: open3d could not write {tmp_ply}")
    os.replace(tmp_ply, ply)

    camera = look_at_camera(points, seq.pose(frames[-1]))
    title = (f"{len(segments)} segments of sequence {seq.name} after frame {frames[-1]} ({len(frames)} scans): {summary}")
    png = os.path.join(args.out, "segments.png")
    used = render_png(o3d, pcd, camera, png, title, RENDERERS if args.renderer == "auto" else (args.renderer,))
    print(f"renderer: {used}", file=sys.stderr)
    print(f"wrote {png} and {ply}", file=sys.stderr)

    if args.show:
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            print("--show: no DISPLAY here, no window (see segments.png)", file=sys.stderr)
        else:
            o3d.visualization.draw_geometries([pcd], window_name="SegMap segments", width=WIDTH, height=HEIGHT,
                                              lookat=camera["center"], front=camera["front"], up=camera["up"],
                                              zoom=camera["zoom"])




def look_at_camera(points, last_pose):
    """Looking at the middle of the segments from behind and above the last scan's sensor, z up."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    center = (lo + hi) / 2
    size = float(np.linalg.norm(hi - lo))
    forward = np.array([last_pose[0, 0], last_pose[1, 0], 0.0])
    forward = forward / np.linalg.norm(forward) if np.linalg.norm(forward) > 1e-9 else np.array([1.0, 0.0, 0.0])
    up = np.array([0.0, 0.0, 1.0])
    eye = center - 0.6 * size * forward + 0.35 * size * up
    front = (eye - center) / np.linalg.norm(eye - center)  # Open3D's "front": from the centre towards the eye
    return {"center": center, "eye": eye, "up": up, "front": front, "zoom": 0.6, "fov": 50.0, "size": size}


def render_png(o3d, pcd, camera, path, title, renderers):
    """segments.png by the first renderer that works; returns its description."""
    for name in renderers:
        try:
            if name == "offscreen":
                image = render_offscreen(o3d, pcd, camera)
                used = "open3d.visualization.rendering.OffscreenRenderer"
            elif name == "visualizer":
                image = render_visualizer(o3d, pcd, camera)
                used = "open3d.visualization.Visualizer (invisible window, capture_screen_float_buffer)"
            else:
                save_figure(path, matplotlib_figure(pcd, camera, title))
                return "matplotlib (Agg) from the Open3D cloud's points and colours"
        except Exception as e:  # Open3D raises RuntimeError without EGL/OSMesa; anything else: try the next
            message = re.sub(r"\x1b\[[0-9;]*m", "", str(e)).strip()  # Open3D's messages carry terminal colours
            print(f"renderer {name} failed: {type(e).__name__}: {message}", file=sys.stderr)
            continue
        save_figure(path, image_figure(image, title, used))
        return used
    sys.exit(f"segments_open3d.py: no renderer worked ({', '.join(renderers)})")


def check_image(image, what):
    image = np.asarray(image)
    if image.ndim != 3 or image.size == 0 or float(image.std()) == 0.0:
        raise RenderFailed(f"{what} gave a blank image")
    return image


def render_offscreen(o3d, pcd, camera):
    rendering = o3d.visualization.rendering
    renderer = rendering.OffscreenRenderer(WIDTH, HEIGHT)  # RuntimeError without EGL/OSMesa
    material = rendering.MaterialRecord()
    material.shader = "defaultUnlit"
    material.point_size = 2.0
    renderer.scene.set_background([1.0, 1.0, 1.0, 1.0])
    renderer.scene.add_geometry("segments", pcd, material)
    renderer.setup_camera(camera["fov"], camera["center"], camera["eye"], camera["up"])
    image = check_image(renderer.render_to_image(), "OffscreenRenderer")
    return image[..., :3].astype(np.float64) / 255.0


def render_visualizer(o3d, pcd, camera):
    vis = o3d.visualization.Visualizer()
    if not vis.create_window(window_name="segments", width=WIDTH, height=HEIGHT, visible=False):
        raise RenderFailed("Visualizer.create_window(visible=False) failed (no display for GLFW)")
    try:
        vis.add_geometry(pcd)
        opt = vis.get_render_option()
        opt.point_size = 2.0
        opt.background_color = np.array([1.0, 1.0, 1.0])
        ctr = vis.get_view_control()
        ctr.set_lookat(camera["center"])
        ctr.set_front(camera["front"])
        ctr.set_up(camera["up"])
        ctr.set_zoom(camera["zoom"])
        vis.poll_events()
        vis.update_renderer()
        image = check_image(vis.capture_screen_float_buffer(do_render=True), "capture_screen_float_buffer")
    finally:
        vis.destroy_window()
    return np.clip(image[..., :3], 0.0, 1.0)


def legend_handles():
    from matplotlib.patches import Patch
    return [Patch(color=np.array(segmap.segment_class_colour(c)) / 255.0, label=segmap.segment_class_name(c))
            for c in (0, 1, 2, -1)]


def image_figure(image, title, used):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(WIDTH / 100, HEIGHT / 100 + 0.5))
    ax = fig.add_axes((0, 0, 1, HEIGHT / (HEIGHT + 50)))
    ax.imshow(image)
    ax.set_axis_off()
    fig.legend(handles=legend_handles(), loc="upper right", ncol=4, fontsize=9, frameon=False)
    fig.text(0.01, 1 - 25 / (HEIGHT + 50), f"{title}\nrendered by {used}", fontsize=9, va="center")
    return fig


def matplotlib_figure(pcd, camera, title):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    p = np.asarray(pcd.points)
    c = np.asarray(pcd.colors)
    fig = plt.figure(figsize=(16, 8))
    # Left: the Open3D camera's view direction (azimuth and elevation of the eye seen from the centre).
    v = camera["eye"] - camera["center"]
    elev = float(np.degrees(np.arctan2(v[2], np.hypot(v[0], v[1]))))
    azim = float(np.degrees(np.arctan2(v[1], v[0])))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=0.6, c=c, depthshade=False, linewidths=0)
    lo, hi = p.min(axis=0), p.max(axis=0)
    extent = np.maximum(hi - lo, 1.0)
    ax.set_xlim(lo[0], lo[0] + extent[0])
    ax.set_ylim(lo[1], lo[1] + extent[1])
    ax.set_zlim(lo[2], lo[2] + extent[2])
    ax.set_box_aspect(tuple(extent), zoom=1.3)  # metres alike on all axes
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.set_zticks([])  # a few metres of height: its ticks would only crowd
    ax.tick_params(labelsize=7)
    ax.set_title(f"3D from the Open3D renderers' camera (heights {lo[2]:.1f} to {hi[2]:.1f} m)", fontsize=9)
    # Right: top-down, higher points drawn last.
    ax2 = fig.add_subplot(1, 2, 2)
    order = np.argsort(p[:, 2], kind="stable")
    ax2.scatter(p[order, 0], p[order, 1], s=0.3, c=c[order], linewidths=0)
    ax2.set_aspect("equal")
    ax2.set_xlabel("x [m]", fontsize=8)
    ax2.set_ylabel("y [m]", fontsize=8)
    ax2.tick_params(labelsize=7)
    ax2.grid(True, alpha=0.3)
    ax2.set_title("top-down", fontsize=9)
    fig.legend(handles=legend_handles(), loc="upper right", ncol=4, fontsize=9, frameon=False)
    fig.text(0.01, 0.975, f"{title}\nrendered by matplotlib (Agg) from the Open3D cloud (no Open3D renderer here)",
             fontsize=9, va="center")
    fig.subplots_adjust(left=0.02, right=0.98, bottom=0.06, top=0.92, wspace=0.1)
    return fig


def save_figure(path, fig):
    import matplotlib.pyplot as plt
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    os.replace(tmp, path)




if __name__ == "__main__":
    try:
        main()
    except segmap.Error as e:
        sys.exit(f"segments_open3d.py: {e}")
