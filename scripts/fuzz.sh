#!/usr/bin/env bash
# Fuzzes segmap's input readers with libFuzzer (clang, ASan + UBSan): the KITTI scan, label, poses,
# calib and times readers, the YAML config loader, the HDF5 dataset reader and the map file reader
# (tests/fuzz/fuzz_targets.hpp says what each target checks).
#
#   scripts/fuzz.sh TARGET SECONDS       fuzz one target (scan labels poses calib times yaml dataset map)
#   scripts/fuzz.sh all SECONDS          every target, SECONDS each
#   scripts/fuzz.sh all --ci             every target, a fixed budget (seed 1, 4000 runs, at most 30 s each)
#   scripts/fuzz.sh --replay             the seeds and tests/fuzz/regressions/ under the sanitizers
#
# Builds tests/fuzz/libfuzzer/ into ${SEGMAP_FUZZ_BUILD_DIR:-build-fuzz} (installs clang first when it is
# missing). The corpus grows in build-fuzz/corpus/TARGET, seeded by segmap's own writers (segmap-fuzz-replay
# seeds). An input that crashes a target, trips a sanitizer, breaks its contract or runs over 10 s (a hang)
# is copied to tests/fuzz/regressions/TARGET/, which every test run replays: fix the reader, commit the
# input beside the fix. Exit 0 when no target found anything.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; }
[ $# -ge 1 ] || { usage; exit 2; }
case "$1" in -h|--help) usage; exit 0 ;; esac

TARGETS=(scan labels poses calib times yaml dataset map trajectory cloud2)
MODE=fuzz
case "$1" in
  --replay) MODE=replay; SELECTED=() ;;
  all) SELECTED=("${TARGETS[@]}") ;;
  *)
    SELECTED=("$1")
    [[ " ${TARGETS[*]} " == *" $1 "* ]] || { echo "fuzz: no target '$1' (targets: ${TARGETS[*]})" >&2; exit 2; } ;;
esac
BUDGET=()
if [ "$MODE" = fuzz ]; then
  [ $# -eq 2 ] || { echo "fuzz: give SECONDS or --ci after the target (try --help)" >&2; exit 2; }
  if [ "$2" = --ci ]; then
    BUDGET=(-seed=1 -runs=4000 -max_total_time=30)
  elif [[ "$2" =~ ^[0-9]+$ ]] && [ "$2" -gt 0 ]; then
    BUDGET=(-max_total_time="$2")
  else
    echo "fuzz: SECONDS must be a positive whole number, not '$2'" >&2; exit 2
  fi
fi

CLANG_PACKAGES=(clang-14 libclang-rt-14-dev)
missing=()
for p in "${CLANG_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO=sudo
  echo "fuzz: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -q >/dev/null
  $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/tmp/segmap-fuzz-install.log 2>&1 || {
    tail -n 20 /tmp/segmap-fuzz-install.log >&2; echo "fuzz: apt-get install failed" >&2; exit 1; }
fi
scripts/install-deps.sh  # the libraries the readers link

B=${SEGMAP_FUZZ_BUILD_DIR:-build-fuzz}
if [ ! -f "$B/build.ninja" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S tests/fuzz/libfuzzer -B "$B" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    >"$B.configure.log" 2>&1 || { cat "$B.configure.log" >&2; echo "fuzz: configure failed" >&2; exit 1; }
fi
cmake --build "$B" -j "$(nproc)" >"$B.build.log" 2>&1 || { tail -n 40 "$B.build.log" >&2; echo "fuzz: build failed" >&2; exit 1; }

# Leaks are not findings here (the readers' caches live to exit); everything else aborts.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
rm -rf "$B/seeds"
"$B/segmap-fuzz-replay" seeds "$B/seeds" >/dev/null

if [ "$MODE" = replay ]; then
  exec "$B/segmap-fuzz-replay" all "$B/seeds" tests/fuzz/regressions
fi

found=0
for t in "${SELECTED[@]}"; do
  mkdir -p "$B/corpus/$t" "$B/crashes/$t"
  log="$B/fuzz-$t.log"
  start=$(date +%s)
  if "$B/fuzz_$t" "$B/corpus/$t" "$B/seeds/$t" "${BUDGET[@]}" -artifact_prefix="$B/crashes/$t/" \
       -rss_limit_mb=4096 -timeout=10 -print_final_stats=1 >"$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo '?')
    echo "fuzz: $t: clean, $runs runs in $(( $(date +%s) - start )) s, corpus $(ls "$B/corpus/$t" | wc -l) inputs"
  else
    found=1
    mkdir -p "tests/fuzz/regressions/$t"
    for c in "$B/crashes/$t"/*; do
      [ -f "$c" ] && cp "$c" "tests/fuzz/regressions/$t/" && echo "fuzz: $t: kept $(basename "$c") in tests/fuzz/regressions/$t/"
    done
    grep -m1 -E 'segmap-fuzz:|ERROR: (AddressSanitizer|libFuzzer)|runtime error' "$log" >&2 || true
    echo "fuzz: $t: FOUND a failing input (log: $log)" >&2
  fi
done
exit $found
