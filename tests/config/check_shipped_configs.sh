#!/usr/bin/env bash
# Every config the repository ships loads in the program it is for (no unknown key, no value out of
# range): a typo in configs/ fails here, not in a user's two-hour run.
# usage: check_shipped_configs.sh SOURCE_DIR BIN_DIR
set -uo pipefail
SRC=$1 BIN=$2
fail=0 n=0
check() {  # check PROGRAM [SUBCOMMAND] DIR
  local prog=$1 sub=$2 dir=$3 f
  [ -x "$BIN/$prog" ] || { echo "skip $dir: $BIN/$prog is not built"; return 0; }
  for f in "$SRC/configs/$dir"/*.yaml; do
    n=$((n + 1))
    # shellcheck disable=SC2086
    if ! out=$("$BIN/$prog" $sub --config "$f" --print-config 2>&1 >/dev/null); then
      echo "FAIL $f ($prog $sub): $out"; fail=1
    fi
  done
}
check segmap-simulate "" sim
check segmap-train "" train
check segmap-localize "" localize
check segmap-dataset extract dataset
echo "$n shipped configs checked"
[ "$n" -gt 0 ] || { echo "no config checked"; exit 1; }
exit $fail
