#!/usr/bin/env bash
# Writes the policy table of docs/architecture.md ("Bad input") from the invariant lists
# (segmap/common/input_policy.hpp): the test that compares them leaves the table it wants in
# $TMPDIR/segmap-policy-table.md, and this splices it between the document's markers.
#   scripts/policy-table.sh [BUILD_DIR]   (default: build)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
table="${TMPDIR:-/tmp}/segmap-policy-table.md"
rm -f "$table"
"$build/tests/bad_input/test_bad_input_matrix" "the policy table of docs/architecture.md is the invariant lists" > /dev/null || true
if [[ ! -f "$table" ]]; then
  echo "policy-table.sh: the table is already the invariant lists (or $build/tests/bad_input/test_bad_input_matrix is missing)"
  exit 0
fi
/usr/bin/python3 - "$table" <<'PY'
import sys
doc_path = "docs/architecture.md"
doc = open(doc_path).read()
begin = "<!-- policy-table: generated from the invariant lists (segmap/common/input_policy.hpp) -->\n"
end = "<!-- policy-table end -->"
a, b = doc.index(begin) + len(begin), doc.index(end)
new = doc[:a] + open(sys.argv[1]).read() + doc[b:]
tmp = doc_path + ".tmp"
open(tmp, "w").write(new)
import os
os.replace(tmp, doc_path)
print("policy-table.sh: wrote the table into", doc_path)
PY
