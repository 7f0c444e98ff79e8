#!/usr/bin/env python3
"""Longest Rust functions of a tree (lines from the `fn` line to its closing brace), for docs/architecture.md.

Usage: python3 scripts/fn_lengths.py [ROOT] [N]   (default: the repository, 12 rows)
A function ends at the first line after its signature that closes a brace at the `fn` line's indentation; tests
(`mod tests` blocks and files named tests.rs) are left out. Approximate for macros; good enough for ranking.
"""
import os
import re
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "."
n = int(sys.argv[2]) if len(sys.argv) > 2 else 12
fn_re = re.compile(r"^(\s*)(pub(\([a-z]+\))?\s+)?(const\s+)?(async\s+)?fn\s+([A-Za-z0-9_]+)")
rows = []
for base in ("src", "crates"):
    for d, _, files in os.walk(os.path.join(root, base)):
        for f in files:
            if not f.endswith(".rs") or f == "tests.rs":
                continue
            path = os.path.join(d, f)
            lines = open(path, encoding="utf-8").read().split("\n")
            in_tests = None
            for i, line in enumerate(lines):
                if re.match(r"^\s*mod tests\b", line):
                    in_tests = len(line) - len(line.lstrip())
                m = fn_re.match(line)
                if not m or in_tests is not None:
                    continue
                indent = m.group(1)
                if line.rstrip().endswith(";"):
                    continue  # a declaration without a body
                if "{" in line and line.rstrip().endswith("}"):
                    rows.append((1, os.path.relpath(path, root), m.group(6)))
                    continue
                for j in range(i + 1, len(lines)):
                    if lines[j].startswith(indent + "}"):
                        rows.append((j - i + 1, os.path.relpath(path, root), m.group(6)))
                        break
rows.sort(reverse=True)
for length, path, name in rows[:n]:
    print(f"{length:5d}  {path}  {name}")
