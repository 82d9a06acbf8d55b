#!/usr/bin/env bash
# Behaviour check for restructurings: runs the main job at a base revision and at the working tree
# and compares the files that must stay byte-identical: out/study/{runs.csv,runs.json,summary.md},
# every modelDescription.xml inside out/fmu/*.fmu, and the root modelDescription.xml.
#
# Usage: tests/compare_outputs.sh [BASE]     (BASE: a git revision, default HEAD~1)
# The base is checked out into a temporary worktree and built in this repository's target folder
# (dependencies are shared, only the workspace crates build twice). Exit 0 when everything is
# identical, 1 with the differing files listed otherwise. Not part of tests/run.sh (it builds twice).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
base=${1:-HEAD~1}
rev=$(git rev-parse --verify "$base^{commit}")
tmp=$(mktemp -d)
cleanup() {
  git worktree remove --force "$tmp/base-src" >/dev/null 2>&1 || true
  rm -rf "$tmp"
}
trap cleanup EXIT

export CARGO_TARGET_DIR="$root/target"
main_job() { # SRC OUT
  (cd "$1" && cargo run --release --quiet -- all --quiet --out "$2" >"$2.log" 2>&1) || {
    echo "main job failed in $1 (log: $2.log):" >&2
    tail -20 "$2.log" >&2
    exit 2
  }
}

git worktree add --detach --quiet "$tmp/base-src" "$rev"
echo "main job at base ${rev:0:10} ..."
main_job "$tmp/base-src" "$tmp/base"
cp "$tmp/base-src/modelDescription.xml" "$tmp/base/modelDescription.xml"
echo "main job in the working tree ..."
# Cargo names both checkouts' workspace crates alike in the shared target and judges freshness
# by modification times: the base build is newer than these sources, so mark them newer again.
find "$root/src" "$root/fmu/src" "$root/viewer/src" "$root/cli/src" -name '*.rs' -exec touch {} +
main_job "$root" "$tmp/new"
cp "$root/modelDescription.xml" "$tmp/new/modelDescription.xml"

extract() { # OUT: each FMU's modelDescription.xml as OUT/xml/<name>.xml
  mkdir -p "$1/xml"
  for f in "$1"/fmu/*.fmu; do
    unzip -p "$f" modelDescription.xml >"$1/xml/$(basename "$f" .fmu).xml"
  done
}
extract "$tmp/base"
extract "$tmp/new"

failed=0
compared=0
files=(study/runs.csv study/runs.json study/summary.md modelDescription.xml)
for f in "$tmp"/base/xml/*.xml "$tmp"/new/xml/*.xml; do
  files+=("xml/$(basename "$f")")
done
for f in $(printf '%s\n' "${files[@]}" | sort -u); do
  if [ ! -f "$tmp/base/$f" ] || [ ! -f "$tmp/new/$f" ]; then
    echo "only on one side: $f"
    failed=1
  elif ! cmp -s "$tmp/base/$f" "$tmp/new/$f"; then
    echo "differs: $f"
    diff "$tmp/base/$f" "$tmp/new/$f" | head -10 || true
    failed=1
  fi
  compared=$((compared + 1))
done
if [ $failed -eq 0 ]; then
  echo "identical: $compared files (base ${rev:0:10} vs working tree)"
fi
exit $failed
