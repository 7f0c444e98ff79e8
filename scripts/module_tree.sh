#!/usr/bin/env bash
# The module tree of docs/architecture.md: one line per source folder, its .rs files without the extension.
#   scripts/module_tree.sh [REV]     the tree of the working copy, or of commit REV (git ls-tree)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -gt 0 ]; then files=$(git ls-tree -r --name-only "$1" -- src crates/takeover/src | grep '\.rs$'); else
  files=$(git ls-files -co --exclude-standard -- src crates/takeover/src | grep '\.rs$'); fi
echo "$files" | awk -F/ '{f=$NF; sub(/\.rs$/,"",f); d=$0; sub("/[^/]*$","",d); if (c[d]++) m[d]=m[d]", "f; else m[d]=f} END {for (d in m) print d"/: "m[d]}' \
  | sort | while IFS= read -r line; do
    dir=${line%%: *}; list=$(echo "${line#*: }" | tr ',' '\n' | sed 's/^ //' | sort | paste -sd, - | sed 's/,/, /g')
    echo "$dir: $list"; done
echo "($(echo "$files" | wc -l) files)"
