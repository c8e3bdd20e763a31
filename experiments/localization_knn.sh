#!/usr/bin/env bash
# Global localization against the number of retrieved neighbours (does a better
# descriptor localize better?). On the demo's test drive recall over revisits saturates at k = 64
# (0.999 with either CNN), which hides the descriptor; with fewer neighbours per segment only a
# descriptor that ranks the right map segment near the top keeps finding the 7 consistent
# correspondences. Runs segmap-localize --mode map-query for every descriptor and every k on the
# same drive, map and queries, and writes OUT/knn.csv, OUT/knn.png (recall over revisits against k)
# and OUT/README.md (the table and every command).
#
#   experiments/localization_knn.sh OUT --model NAME=MODEL.pt [--model NAME=M ...] [--eigen]
#                                   [--kitti DIR] [--sequence S] [--map-scans N] [--k 2,4,8,16,64]
#                                   [--config FILE] [--force]
#
#   --model NAME=M  a TorchScript descriptor from segmap-train (repeatable; NAME labels its rows).
#   --eigen         also the eigenvalue descriptor.
#   --kitti DIR     the drive (default demo-out/sim/test, the demo's test drive), sequence 00.
#   --map-scans N   scans that build the map (default 500: the first pass of configs/sim/demo-test.yaml).
#   --k LIST        neighbours retrieved per query segment (localizer.knn; default 2,4,8,16,64).
#   --config FILE   segmap-localize config (default configs/localize/sim.yaml, the demo's).
# A rerun into the same OUT reuses every finished run (OUT/runs/NAME-kK/summary.yaml); --force redoes them.
# Runs one at a time under nice -n 10. Same inputs, same output.
set -euo pipefail
SRC=$(cd "$(dirname "$0")/.." && pwd)
BUILD_DIR=${SEGMAP_BUILD_DIR:-$SRC/build}
BIN=$BUILD_DIR/bin
usage() { sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; }

OUT=""
MODELS=()
EIGEN=0
KITTI=$SRC/demo-out/sim/test
SEQ=00
MAP_SCANS=500
KS=2,4,8,16,64
CONFIG=$SRC/configs/localize/sim.yaml
FORCE=0
while [ $# -gt 0 ]; do
  case "$1" in
    --model) MODELS+=("$2"); shift 2 ;;
    --eigen) EIGEN=1; shift ;;
    --kitti) KITTI=$2; shift 2 ;;
    --sequence) SEQ=$2; shift 2 ;;
    --map-scans) MAP_SCANS=$2; shift 2 ;;
    --k) KS=$2; shift 2 ;;
    --config) CONFIG=$2; shift 2 ;;
    --force) FORCE=1; shift ;;
    -h|--help) usage; exit 0 ;;
    -*) echo "localization_knn.sh: unknown option '$1' (try --help)" >&2; exit 2 ;;
    *) [ -z "$OUT" ] || { echo "localization_knn.sh: one OUT folder only ('$1')" >&2; exit 2; }; OUT=$1; shift ;;
  esac
done
[ -n "$OUT" ] || { usage >&2; exit 2; }
[ ${#MODELS[@]} -gt 0 ] || [ "$EIGEN" = 1 ] || { echo "localization_knn.sh: give --model NAME=M and/or --eigen" >&2; exit 2; }
case "$MAP_SCANS" in ''|*[!0-9]*) echo "localization_knn.sh: --map-scans '$MAP_SCANS' is not a number" >&2; exit 2 ;; esac
IFS=',' read -r -a K_LIST <<< "$KS"
for k in "${K_LIST[@]}"; do
  case "$k" in ''|*[!0-9]*|0) echo "localization_knn.sh: --k: '$k' is not a positive number" >&2; exit 2 ;; esac
done
for m in "${MODELS[@]}"; do
  case "$m" in *=*) ;; *) echo "localization_knn.sh: --model '$m': expected NAME=MODEL.pt" >&2; exit 2 ;; esac
  [ -f "${m#*=}" ] || { echo "localization_knn.sh: model '${m#*=}' does not exist" >&2; exit 2; }
done
[ -d "$KITTI/sequences/$SEQ" ] || { echo "localization_knn.sh: $KITTI/sequences/$SEQ: no such drive (run scripts/demo.sh, or give --kitti)" >&2; exit 2; }
[ -f "$CONFIG" ] || { echo "localization_knn.sh: config '$CONFIG' does not exist" >&2; exit 2; }
[ -x "$BIN/segmap-localize" ] || { echo "localization_knn.sh: $BIN/segmap-localize is missing: build first (scripts/build.sh)" >&2; exit 1; }
mkdir -p "$OUT/runs"
OUT=$(cd "$OUT" && pwd)
: > "$OUT/commands.txt.tmp"

DESCS=()
for m in "${MODELS[@]}"; do DESCS+=("${m%%=*}|--model ${m#*=}"); done
[ "$EIGEN" = 1 ] && DESCS+=("eigen|--descriptor eigen")
T0=$SECONDS
n=0
total=$(( ${#DESCS[@]} * ${#K_LIST[@]} ))
for d in "${DESCS[@]}"; do
  name=${d%%|*}
  read -r -a dargs <<< "${d#*|}"
  for k in "${K_LIST[@]}"; do
    n=$((n + 1))
    run=$OUT/runs/$name-k$k
    cmd=("$BIN/segmap-localize" --kitti "$KITTI" --sequence "$SEQ" "${dargs[@]}" --config "$CONFIG" --mode map-query
         --set map_scans="$MAP_SCANS" --set localizer.knn="$k" --no-plots --out "$run")
    echo "${cmd[*]}" | sed "s#$SRC/##g" >> "$OUT/commands.txt.tmp"
    if [ "$FORCE" = 0 ] && [ -s "$run/summary.yaml" ]; then
      echo "[localization_knn] $n/$total $name k=$k: done before, reused"
      continue
    fi
    elapsed=$((SECONDS - T0))
    echo "[localization_knn] $n/$total $name k=$k (${elapsed} s so far)"
    rm -rf "$run"
    if ! nice -n 10 "${cmd[@]}" > "$OUT/runs/$name-k$k.log" 2>&1; then
      tail -5 "$OUT/runs/$name-k$k.log" >&2
      echo "localization_knn.sh: $name k=$k failed; its log: $OUT/runs/$name-k$k.log" >&2
      exit 1
    fi
  done
done
mv "$OUT/commands.txt.tmp" "$OUT/commands.txt"

SEGMAP_EXPERIMENTS=$SRC/experiments /usr/bin/python3 - "$OUT" "$KS" "${DESCS[@]}" <<'EOF'
import csv, math, os, sys
sys.path.insert(0, os.environ["SEGMAP_EXPERIMENTS"])
from demo_report import read_summary_yaml as summary  # segmap-localize's flat summary.yaml
out, ks = sys.argv[1], [int(k) for k in sys.argv[2].split(",")]
names = [d.split("|", 1)[0] for d in sys.argv[3:]]

def number(s, what):
    x = float(s)  # 'null' and missing keys raise: a run without revisits is not scored
    if not math.isfinite(x):
        raise SystemExit("localization_knn: %s is not finite (%s)" % (what, s))
    return x

rows = []
for name in names:
    for k in ks:
        path = os.path.join(out, "runs", "%s-k%d" % (name, k), "summary.yaml")
        s = summary(path)
        g = lambda key: s.get("segmap." + key)
        try:
            rows.append({"descriptor": name, "k": k,
                         "recall_revisit": number(g("recall_revisit"), path + ": recall_revisit"),
                         "recall_all": number(g("recall_all"), path + ": recall_all"),
                         "precision_3m": number(g("precision_3m"), path + ": precision_3m"),
                         "median_error_m": number(g("median_error_m"), path + ": median_error_m"),
                         "revisit_queries": int(g("revisit_queries")), "queries": int(g("queries"))})
        except (TypeError, ValueError) as e:
            raise SystemExit("localization_knn: %s: a figure is missing or unreadable (%s)" % (path, e))
tmp = os.path.join(out, "knn.csv.tmp")
with open(tmp, "w", newline="") as f:
    w = csv.DictWriter(f, fieldnames=list(rows[0]))
    w.writeheader()
    w.writerows(rows)
os.replace(tmp, os.path.join(out, "knn.csv"))

lines = ["# Global localization against retrieved neighbours", "",
         "map-query on the same drive, map and queries for each descriptor and k (`localizer.knn`); "
         "commands in `commands.txt`.", "",
         "| descriptor | k | recall over revisits | recall, all queries | precision 3 m | median error [m] |",
         "| --- | --- | --- | --- | --- | --- |"]
for r in rows:
    lines.append("| %s | %d | %.4f | %.4f | %.4f | %.3f |" % (r["descriptor"], r["k"], r["recall_revisit"],
                                                          r["recall_all"], r["precision_3m"], r["median_error_m"]))
lines.append("")
lines.append("%d revisit queries of %d." % (rows[0]["revisit_queries"], rows[0]["queries"]))
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.figure(figsize=(6, 4))
    for name in names:
        rr = [r for r in rows if r["descriptor"] == name]
        plt.plot([r["k"] for r in rr], [r["recall_revisit"] for r in rr], "o-", label=name)
    plt.xscale("log", base=2)
    plt.xticks(ks, [str(k) for k in ks])
    plt.xlabel("neighbours retrieved per segment (k)")
    plt.ylabel("recall over revisit queries")
    plt.grid(alpha=0.3)
    plt.legend()
    plt.tight_layout()
    plt.savefig(os.path.join(out, "knn.png.tmp.png"), dpi=130)
    os.replace(os.path.join(out, "knn.png.tmp.png"), os.path.join(out, "knn.png"))
    lines += ["", "![recall against k](knn.png)"]
except ImportError:
    lines += ["", "(no plot: python3-matplotlib is not installed)"]
tmp = os.path.join(out, "README.md.tmp")
open(tmp, "w").write("\n".join(lines) + "\n")
os.replace(tmp, os.path.join(out, "README.md"))
print("\n".join(lines[4:4 + 2 + len(rows)]))
print("wrote %s/knn.csv, knn.png, README.md" % out)
EOF
