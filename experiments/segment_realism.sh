#!/usr/bin/env bash
# Real against simulated SEGMENTS, feature by feature (docs/simulator.md, "Segments: real against
# simulated"). Every scan is segmented on its own (configs/segmentation/kitti.yaml's defaults, the
# sequence's pose) by `segmap-scan-stats --segment-stats`; the per-segment CSVs and planar-patch
# CSVs of the real and the simulated scans are then compared: median [p10-p90] of each feature on
# both sides, ranked by the two-sample Kolmogorov-Smirnov statistic, for all segments and for those
# whose centroid is 5-25 m from the sensor; PNG histograms of the largest differences.
#
# usage: experiments/segment_realism.sh OUT_DIR
#   real:      $SEGMAP_KITTI_FIXTURES (../shared/kitti: KITTI 00 and 08) and $SEGMAP_KITTI_ODOMETRY
#              (../shared/kitti-odometry: KITTI 00 scans 0-10; the frames it holds are not read
#              twice); the real side is skipped with a message when neither is set
#   simulated: $SEGMAP_SIM_DIR (default demo-out/sim/test), every $SEGMAP_SIM_EVERY-th scan (50),
#              when it holds a sequence 00; else a short town-loops drive simulated into OUT_DIR
#   binaries:  ${SEGMAP_BUILD_DIR:-build}/bin
# Writes OUT_DIR/segment_realism.md, OUT_DIR/{real,sim}_*.csv (+ _planar.csv), OUT_DIR/*.png.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${SEGMAP_BUILD_DIR:-build}/bin
if [ $# -ne 1 ]; then
  echo "usage: $0 OUT_DIR" >&2
  exit 2
fi
OUT=$1
mkdir -p "$OUT"
rm -f "$OUT"/real_*.csv "$OUT"/sim_*.csv
LOG="$OUT/scan_stats.log"
: >"$LOG"

stats() {  # NAME ARGS... : one segmap-scan-stats run into OUT/NAME.csv, its report appended to the log
  local name=$1
  shift
  echo "== segmap-scan-stats $* --segment-stats $OUT/$name.csv" | tee -a "$LOG"
  "$BIN/segmap-scan-stats" "$@" --segment-stats "$OUT/$name.csv" >>"$LOG"
}

frames_of() {  # DATASET SEQUENCE: frame numbers present, one a line
  find "$1/sequences/$2/velodyne" -name '*.bin' -printf '%f\n' | sed 's/\.bin$//; s/^0*\([0-9]\)/\1/' | sort -n
}

have_real=0
odo_frames=""
if [ -n "${SEGMAP_KITTI_ODOMETRY:-}" ]; then
  stats real_odometry00 --kitti "$SEGMAP_KITTI_ODOMETRY" --sequence 00
  odo_frames=$(frames_of "$SEGMAP_KITTI_ODOMETRY" 00)
  have_real=1
fi
if [ -n "${SEGMAP_KITTI_FIXTURES:-}" ]; then
  rest=$(comm -23 <(frames_of "$SEGMAP_KITTI_FIXTURES" 00 | sort) <(printf '%s\n' $odo_frames | sort) | sort -n | paste -sd, -)
  if [ -n "$rest" ]; then stats real_kitti00 --kitti "$SEGMAP_KITTI_FIXTURES" --sequence 00 --frames "$rest"; fi
  stats real_kitti08 --kitti "$SEGMAP_KITTI_FIXTURES" --sequence 08
  have_real=1
fi
if [ $have_real = 0 ]; then
  echo "SEGMAP_KITTI_FIXTURES and SEGMAP_KITTI_ODOMETRY are not set (../shared/kitti, ../shared/kitti-odometry):" \
    "skipping the real side, simulated figures only" >&2
fi

SIM=${SEGMAP_SIM_DIR:-demo-out/sim/test}
if [ -d "$SIM/sequences/00/velodyne" ]; then
  stats sim_test00 --kitti "$SIM" --sequence 00 --every "${SEGMAP_SIM_EVERY:-50}"
  sim_desc="$SIM sequence 00, every ${SEGMAP_SIM_EVERY:-50}th scan"
else
  echo "$SIM holds no sequence 00: simulating 300 scans of town-loops into $OUT/sim-town-loops" >&2
  "$BIN/segmap-simulate" --config configs/sim/town-loops.yaml --set output.max_scans=300 \
    --out "$OUT/sim-town-loops" --sequence 00 --quiet
  stats sim_town_loops00 --kitti "$OUT/sim-town-loops" --sequence 00 --every 10
  sim_desc="town-loops (300 scans simulated), every 10th scan"
fi

SIM_DESC=$sim_desc /usr/bin/python3 - "$OUT" <<'PY'
import csv, glob, math, os, sys

import numpy as np
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

out = sys.argv[1]
LO, HI = 5.0, 25.0
TEXT = {"_src", "sequence", "frame", "segment_id", "ground_source", "majority_class", "majority_semantic"}


def read(pattern):
    rows = []
    for path in sorted(glob.glob(os.path.join(out, pattern))):
        src = os.path.basename(path)[:-4].replace("_planar", "").split("_", 1)[1]
        with open(path) as f:
            rows += [dict(r, _src=src) for r in csv.DictReader(f)]
    return rows


def col(rows, name, sel=lambda r: True):
    v = np.array([float(r[name]) for r in rows if sel(r)], dtype=float)
    return v[np.isfinite(v)]


def ks(a, b):
    """Two-sample Kolmogorov-Smirnov statistic: the largest gap between the empirical CDFs."""
    if len(a) == 0 or len(b) == 0:
        return float("nan")
    a, b = np.sort(a), np.sort(b)
    x = np.concatenate([a, b])
    return float(np.max(np.abs(np.searchsorted(a, x, side="right") / len(a) -
                               np.searchsorted(b, x, side="right") / len(b))))


def q(v):
    return (np.nan, np.nan, np.nan) if len(v) == 0 else tuple(np.percentile(v, [50, 10, 90]))


def fmt(x):
    if not np.isfinite(x):
        return "-"
    a = abs(x)
    return f"{x:.0f}" if a >= 100 else f"{x:.1f}" if a >= 10 else f"{x:.2f}" if a >= 1 else f"{x:.3f}" if a >= 0.01 else f"{x:.4f}"


def cell(v):
    m, lo, hi = q(v)
    return f"{fmt(m)} [{fmt(lo)}-{fmt(hi)}]"


real, sim = read("real_*[0-9].csv"), read("sim_*[0-9].csv")
real_p, sim_p = read("real_*_planar.csv"), read("sim_*_planar.csv")
if not sim:
    sys.exit("no simulated segments")
features = [c for c in sim[0].keys() if c not in TEXT]
in_range = lambda r: LO <= float(r["range_m"]) <= HI
scans = lambda rows: len({(r["sequence"], r["frame"]) for r in rows})


def comparison(sel_seg, sel_patch):
    res = []
    for f in features:
        a, b = col(real, f, sel_seg), col(sim, f, sel_seg)
        if len(b) == 0:
            continue
        res.append((f, a, b, ks(a, b)))
    for kind in ("horizontal", "vertical"):
        ka = lambda r, kind=kind: r["kind"] == kind and sel_patch(r)
        a, b = col(real_p, "rms_m", ka), col(sim_p, "rms_m", ka)
        res.append((f"planar_rms_{kind}_m (patches)", a, b, ks(a, b)))
    res.sort(key=lambda t: -t[3] if np.isfinite(t[3]) else 1)
    return res


sources = sorted({r["_src"] for r in real})


def by_source(f, b, sel_seg, sel_patch):
    """KS of each real source alone against the simulated values: whether one place drives a difference."""
    ks_each = []
    for src in sources:
        if "patches" in f:
            kind = f.split("_")[2]
            a = col(real_p, "rms_m", lambda r: r["_src"] == src and r["kind"] == kind and sel_patch(r))
        else:
            a = col(real, f, lambda r: r["_src"] == src and sel_seg(r))
        d = ks(a, b)
        ks_each.append("-" if not np.isfinite(d) else f"{d:.2f}")
    return " / ".join(ks_each)


def table(res, sel_seg, sel_patch):
    lines = ["| feature | real median [p10-p90] | sim median [p10-p90] | sim/real median | KS | KS by real source"
             f" ({' / '.join(sources)}) | n real / sim |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for f, a, b, d in res:
        ratio = q(b)[0] / q(a)[0] if len(a) and q(a)[0] != 0.0 else float("nan")
        lines.append(f"| {f} | {cell(a) if len(a) else '-'} | {cell(b)} | {fmt(ratio)} | "
                     f"{'-' if not np.isfinite(d) else f'{d:.2f}'} | {by_source(f, b, sel_seg, sel_patch)} | "
                     f"{len(a)} / {len(b)} |")
    return "\n".join(lines)


def ks_crit(n1, n2):
    return 1.36 * math.sqrt((n1 + n2) / (n1 * n2)) if n1 and n2 else float("nan")


every = lambda r: True
patch_in_range = lambda r: LO <= float(r["range_m"]) <= HI
all_res = comparison(every, every)
near_res = comparison(in_range, patch_in_range)

# Histograms of the largest differences (5-25 m ranking, segment features).
figs = []
for f, a, b, d in [t for t in near_res if "patches" not in t[0]][:6]:
    a_all, b_all = col(real, f, in_range), col(sim, f, in_range)
    pooled = np.concatenate([a_all, b_all])
    lo, hi = np.percentile(pooled, [1, 99])
    if hi <= lo:
        hi = lo + 1e-9
    bins = np.linspace(lo, hi, 40)
    plt.figure(figsize=(5, 3.2))
    if len(a_all):
        plt.hist(np.clip(a_all, lo, hi), bins=bins, density=True, alpha=0.55, label=f"real ({len(a_all)})")
    plt.hist(np.clip(b_all, lo, hi), bins=bins, density=True, alpha=0.55, label=f"sim ({len(b_all)})")
    plt.xlabel(f); plt.ylabel("density"); plt.title(f"{f}, centroid {LO:g}-{HI:g} m, KS {d:.2f}", fontsize=9)
    plt.legend(fontsize=8); plt.tight_layout()
    name = f"hist_{f}.png"
    plt.savefig(os.path.join(out, name), dpi=110); plt.close()
    figs.append(name)
# Planar noise by kind, and density against range.
fig, ax = plt.subplots(1, 2, figsize=(9, 3.2))
for k, kind in enumerate(("horizontal", "vertical")):
    a = col(real_p, "rms_m", lambda r: r["kind"] == kind); b = col(sim_p, "rms_m", lambda r: r["kind"] == kind)
    bins = np.linspace(0, 0.05, 41)
    if len(a):
        ax[k].hist(np.clip(a, 0, 0.05), bins=bins, density=True, alpha=0.55, label=f"real ({len(a)})")
    ax[k].hist(np.clip(b, 0, 0.05), bins=bins, density=True, alpha=0.55, label=f"sim ({len(b)})")
    ax[k].set_xlabel(f"RMS to the plane, {kind} 0.5 m patches [m]"); ax[k].legend(fontsize=8)
plt.tight_layout(); plt.savefig(os.path.join(out, "hist_planar_rms.png"), dpi=110); plt.close()
figs.append("hist_planar_rms.png")
fig, ax = plt.subplots(1, 3, figsize=(13, 3.4))
for k, f in enumerate(("returns_per_m2", "voxels_per_m2", "returns_per_voxel")):
    for rows, lab, mk in ((real, "real", "o"), (sim, "sim", ".")):
        r_, v_ = col(rows, "range_m"), col(rows, f)
        if len(r_) == len(v_) and len(r_):
            ax[k].scatter(r_, v_, s=6, alpha=0.5, marker=mk, label=lab)
    ax[k].set_xlabel("centroid range [m]"); ax[k].set_ylabel(f); ax[k].set_yscale("log"); ax[k].legend(fontsize=8)
plt.tight_layout(); plt.savefig(os.path.join(out, "density_vs_range.png"), dpi=110); plt.close()
figs.append("density_vs_range.png")

# The top features by majority class (labelled scans only), so that the class mix is not the difference.
top = [t[0] for t in near_res if "patches" not in t[0]][:8]
cls_lines = []
for c in ("vegetation", "building", "vehicle"):
    sel = lambda r, c=c: r["majority_class"] == c and in_range(r)
    na, nb = len([r for r in real if sel(r)]), len([r for r in sim if sel(r)])
    if na == 0 or nb == 0:
        continue
    cells = []
    for f in top:
        a, b = col(real, f, sel), col(sim, f, sel)
        cells.append(f"{fmt(q(a)[0])} / {fmt(q(b)[0])} ({ks(a, b):.2f})")
    cls_lines.append(f"| {c} ({na} / {nb}) | " + " | ".join(cells) + " |")

n_all, n_near = (len(real), len(sim)), (sum(map(in_range, real)), sum(map(in_range, sim)))
md = [f"# Segments: real KITTI against simulated\n"]
if not real:
    md.append("No real scans: SEGMAP_KITTI_FIXTURES and SEGMAP_KITTI_ODOMETRY were not set; the simulated side only.\n")
md += [
      f"Real: {len(real)} segments of {scans(real)} scans ({', '.join(sorted({r['sequence'] for r in real})) or 'none'}; "
      f"{len(real_p)} planar patches). Simulated: {len(sim)} segments of {scans(sim)} scans "
      f"({os.environ.get('SIM_DESC', '')}; {len(sim_p)} planar patches). Each scan segmented on its own "
      "(configs/segmentation/kitti.yaml's defaults) by `segmap-scan-stats --segment-stats`. "
      "KS: two-sample Kolmogorov-Smirnov statistic (0: the same distribution, 1: disjoint); "
      f"the 5 % critical value is {ks_crit(*n_all):.2f} for all segments and {ks_crit(*n_near):.2f} for 5-25 m "
      "(the planar rows have many more samples). Sorted by KS.\n",
      "## All ranges\n", table(all_res, every, every), "",
      f"## Centroid {LO:g}-{HI:g} m from the sensor (planar patches: their centroid)\n", table(near_res, in_range, patch_in_range), ""]
if cls_lines:
    md += [f"## The top 5-25 m features by majority class (labelled scans; median real / sim (KS))\n",
           "| class (n real / sim) | " + " | ".join(top) + " |", "| --- |" + " --- |" * len(top)] + cls_lines + [""]
md += ["## Figures\n"] + [f"![{f}]({f})" for f in figs] + [""]
with open(os.path.join(out, "segment_realism.md"), "w") as f:
    f.write("\n".join(md))
print(f"wrote {os.path.join(out, 'segment_realism.md')}")
PY
