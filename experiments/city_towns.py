#!/usr/bin/env python3
"""The towns of experiments/city_scale.sh: simulator configs that differ town by town.

  city_towns.py OUTDIR TOWNS [--quick]

Writes OUTDIR/tNN/map.yaml for each town NN (0 .. TOWNS-1): its seed (1000 + NN; the demo trains on
seed 1 and tests on seed 2, tiny is seed 7, so no city town was seen in training), its world (blocks,
street spacing and width, building heights, parks, vegetation, parked cars, clutter, drawn from the
town's own random generator) and a map drive that passes every street of the town (rows, then
columns, boustrophedon). Towns 0, 1 and 2 also get two query drives through the same town, in the
town's frame like the map drive (output.town_frame):
  q1.yaml  the same day: a loop round the town's inner streets, then the same loop the other way round
           (revisits in the map drive's direction and against it)
  q2.yaml  a later day: another route, and most parked cars moved or gone (parked cars change every
           10 s with probability 0.3 each, as configs/sim/tiny-day2.yaml)
and OUTDIR/towns.csv: town, seed, blocks, placement x,y,z,yaw_deg in the city (towns 2 km apart on a
grid of five columns, each turned by its own yaw), whether it has query drives.
Query drives stop after 400 scans (80 s; --quick: 120).
--quick: tiny two-block towns and short drives (the test suite's small city).
"""
import csv
import os
import random
import sys


def serpentine(bx, by):
    """Waypoints through every street of a bx x by block town: the rows (streets along x) one after the
    other, alternating direction, then the columns (streets along y) likewise."""
    pts = []
    for j in range(by + 1):
        row = [(i, j) for i in range(bx + 1)]
        pts += row if j % 2 == 0 else row[::-1]
    end_i = pts[-1][0]
    cols = list(range(bx + 1)) if end_i == 0 else list(range(bx, -1, -1))
    for n, i in enumerate(cols):
        col = [(i, j) for j in range(by, -1, -1)]
        pts += col if n % 2 == 0 else col[::-1]
    # Consecutive duplicates (the corner shared by the last row and the first column) are one waypoint.
    out = []
    for p in pts:
        if not out or out[-1] != p:
            out.append(p)
    return out


def fmt(points):
    return " ".join(f"{i},{j}" for i, j in points)


def town(index, quick):
    rnd = random.Random(1000 + index)
    if quick:
        bx, by = 2, 1
        world = {"blocks_x": bx, "blocks_y": by, "block_min_m": 60, "block_max_m": 70, "margin_m": 30}
    else:
        bx, by = rnd.choice([(4, 3), (4, 4), (5, 4), (4, 5)])
        lo = rnd.randint(60, 90)
        world = {
            "blocks_x": bx,
            "blocks_y": by,
            "block_min_m": lo,
            "block_max_m": lo + rnd.randint(10, 40),
            "road_width_m": round(rnd.uniform(11, 16), 1),
            "building_min_height_m": round(rnd.uniform(4, 8), 1),
            "building_max_height_m": round(rnd.uniform(12, 35), 1),
            "building_gap_prob": round(rnd.uniform(0.15, 0.5), 2),
            "park_fraction": round(rnd.uniform(0.0, 0.3), 2),
            "parked_cars_per_100m": round(rnd.uniform(4, 14), 1),
            "tree_prob": round(rnd.uniform(0.2, 0.9), 2),
            "clutter_per_100m": round(rnd.uniform(2, 10), 1),
        }
    return bx, by, world


def write_yaml(path, seed, world, waypoints, variant, traffic=None, max_scans=0):
    lines = [f"# {os.path.basename(os.path.dirname(path))}: written by experiments/city_towns.py", f"seed: {seed}", "world:"]
    lines += [f"  {k}: {v}" for k, v in world.items()]
    if traffic:
        lines.append("traffic:")
        lines += [f"  {k}: {v}" for k, v in traffic.items()]
    lines += ["drive:", "  pattern: waypoints", f'  waypoints: "{waypoints}"', f"  variant: {variant}",
              "output:", "  town_frame: true"]
    if max_scans:
        lines.append(f"  max_scans: {max_scans}")
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    quick = "--quick" in sys.argv[1:]
    if len(args) != 2:
        sys.exit(__doc__)
    out, n = args[0], int(args[1])
    rows = []
    for t in range(n):
        bx, by, world = town(t, quick)
        d = os.path.join(out, f"t{t:02d}")
        os.makedirs(d, exist_ok=True)
        seed = 1000 + t
        write_yaml(os.path.join(d, "map.yaml"), seed, world, fmt(serpentine(bx, by)), 0)
        queries = t < 3
        if queries:
            # Inner loop (or the block's loop in a one-row town), then the same loop reversed.
            if quick:
                loop = [(0, 0), (1, 0), (1, 1), (0, 1), (0, 0)]
            else:
                loop = [(1, 1), (bx - 1, 1), (bx - 1, by - 1), (1, by - 1), (1, 1)]
                if loop[0] == loop[1]:
                    loop = [(0, 1), (bx, 1), (bx, by - 1), (0, by - 1), (0, 1)]
            write_yaml(os.path.join(d, "q1.yaml"), seed, world, fmt(loop + loop[::-1][1:]), 1,
                       max_scans=120 if quick else 400)
            day2 = [(0, 0), (bx, 0), (bx, by), (0, by), (0, 0)] if not quick else [(1, 0), (2, 0), (2, 1), (1, 1), (1, 0), (0, 0)]
            write_yaml(os.path.join(d, "q2.yaml"), seed, world, fmt(day2), 2,
                       traffic={"change_period_s": 10, "parked_vanish_prob": 0.3, "parked_move_prob": 0.3},
                       max_scans=120 if quick else 400)
        x, y = (t % 5) * 2000.0, (t // 5) * 2000.0
        rows.append([f"t{t:02d}", seed, f"{bx}x{by}", f"{x:g},{y:g},0,{(t * 47) % 360}", int(queries)])
    tmp = os.path.join(out, "towns.csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["town", "seed", "blocks", "placement", "queries"])
        w.writerows(rows)
    os.replace(tmp, os.path.join(out, "towns.csv"))


if __name__ == "__main__":
    main()
