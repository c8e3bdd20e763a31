#!/usr/bin/env bash
# The LiDAR odometry's ablation on one KITTI-format drive: the default and one change at a time.
#   experiments/odometry_ablation.sh KITTI_DIR SEQUENCE OUT [MAX_SCANS]
# Writes OUT/<variant>/ (segmap-odometry's outputs) and OUT/ablation.csv + OUT/ablation.md: the KITTI
# devkit's errors, the end-point drift, the worst step, the failures and the speed of every variant.
set -euo pipefail
cd "$(dirname "$0")/.."
KITTI=${1:?KITTI_DIR}; SEQ=${2:?SEQUENCE}; OUT=${3:?OUT}; MAX=${4:-0}
BIN=${SEGMAP_BIN:-build/bin}
mkdir -p "$OUT"
variants=(
  "default|"
  "no de-skewing|--set reader.motion_compensated=yes"
  "point-to-point (KISS-ICP)|--set odometry.metric=point_to_point"
  "fixed threshold 0.3 m|--set odometry.fixed_threshold_m=0.3"
  "voxel 0.5 m|--set odometry.voxel_size_m=0.5"
  "voxel 1.5 m|--set odometry.voxel_size_m=1.5"
  "no degeneracy check|--set odometry.degenerate_below=0"
  "de-skew retries 2|--set odometry.deskew_retries=2"
)
echo "variant,translation_percent,rotation_deg_per_m,end_point_drift_m,max_step_m,not_converged,degenerate,scans_per_s" >"$OUT/ablation.csv"
for v in "${variants[@]}"; do
  name=${v%%|*}; args=${v#*|}; dir="$OUT/$(echo "$name" | tr -c 'a-zA-Z0-9.\n' '_')"
  # shellcheck disable=SC2086
  "$BIN/segmap-odometry" --kitti "$KITTI" --sequence "$SEQ" --out "$dir" --no-plots --set max_scans="$MAX" $args \
    >"$dir.log" 2>&1 || { echo "odometry_ablation: '$name' failed, see $dir.log" >&2; continue; }
  /usr/bin/python3 - "$dir/summary.yaml" "$name" >>"$OUT/ablation.csv" <<'PY'
import re, sys
t = open(sys.argv[1]).read()
def g(pat):
    m = re.search(pat, t)
    return m.group(1) if m else ""
print(",".join([sys.argv[2], g(r"kitti_errors: \{translation_percent: ([^,]+)"), g(r"rotation_deg_per_m: ([^,]+), segments"),
                g(r"end_point_drift_m: (\S+)"), g(r"max_m: ([^,]+)"), g(r"not_converged: (\d+)"), g(r"degenerate: (\d+)"),
                g(r"scans_per_s: ([^,]+)")]))
PY
done
/usr/bin/python3 - "$OUT/ablation.csv" >"$OUT/ablation.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| variant | translation [%] | rotation [deg/m] | end-point drift [m] | worst step [m] | not converged | degenerate | scans/s |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for r in rows:
    print("| %s |" % " | ".join(r[k] for k in ["variant", "translation_percent", "rotation_deg_per_m", "end_point_drift_m",
                                                 "max_step_m", "not_converged", "degenerate", "scans_per_s"]))
PY
cat "$OUT/ablation.md"
