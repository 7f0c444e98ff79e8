#!/usr/bin/env python3
"""Link check: every file the docs and the code comments refer to exists.

    python3 scripts/check_links.py [ROOT]      check the repository (default: this script's repository)
    python3 scripts/check_links.py --self-test plant a dead link in a scratch tree and check it is found

What counts as a reference:
- a Markdown link or image `[text](target)` with a relative target (resolved against the Markdown file's folder;
  `#anchors` and `http(s):`/`mailto:` links are not files);
- in Markdown text and in code comments (`//`, `//!`, `///`, `#` in scripts), a repository path: a word that starts
  with one of the repository's top-level folders (`src/`, `docs/`, `scripts/`, …) or is a top-level Markdown file
  (`README.md`, `CHANGELOG.md`, …), e.g. `docs/events.md` or `src/roc/mod.rs`.
A quoted section after a Markdown file (`docs/x.md "Output sets"`, also with a comma between) must name a heading
of that file (the heading contains the text, case and backticks aside), and an anchor of a Markdown link
(`x.md#output-sets`) a heading's GitHub anchor.
Paths with a placeholder (`DIR`, `N`, `*`, `{…}`, `<…>`, `$VAR`) and outputs the tool writes at run time (under
`reports/` or `target/`) are not checked. Each dead reference is printed as `FILE:LINE: TARGET`; exit 1 if any.
"""

import os
import pathlib
import re
import subprocess
import sys
import tempfile

TOP = ("src", "crates", "docs", "scripts", "fixtures", "data-schema", "tests", "examples", "mappings", "fuzz",
       "proptest-regressions", "notes", ".ci")
GENERATED = ("reports/", "target/", "fuzz/target/", "fuzz/artifacts/", "fuzz/corpus/", "fuzz/coverage/")
MD_LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
PATH = re.compile(r"(?<![\w./-])((?:" + "|".join(re.escape(t) for t in TOP) + r")/[\w./-]*[\w/]|[A-Z][A-Z_]+\.md)")
PLACEHOLDER = re.compile(r"[*{}<>$]|(^|/)(DIR|N|NAME|FILE|OUT|ROOT|SET|KIND|TRIP|X|ID)(/|\.|$)|\.\.\.")
CODE_SUFFIXES = {".rs", ".py", ".sh", ".toml", ".sbatch"}
COMMENT = {".rs": re.compile(r"^\s*//[/!]?(.*)$|\s//[/!]?\s(.*)$"), ".py": re.compile(r"^\s*#(.*)$|\s#\s(.*)$"),
           ".sh": re.compile(r"^\s*#(.*)$|\s#\s(.*)$"), ".toml": re.compile(r"^\s*#(.*)$|\s#\s(.*)$"),
           ".sbatch": re.compile(r"^\s*#(.*)$|\s#\s(.*)$")}


def tracked(root):
    try:
        out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=root, capture_output=True,
                             text=True, check=True).stdout.split()
        return [root / p for p in out]
    except (OSError, subprocess.CalledProcessError):
        return [p for p in root.rglob("*") if p.is_file() and "target" not in p.parts and ".git" not in p.parts]


def crate_root(root, f):
    """The folder of the nearest Cargo.toml above `f` (a crate's `examples/x.rs` is relative to its crate)."""
    for d in f.parents:
        if (d / "Cargo.toml").exists() or d == root:
            return d
    return root


def known_paths(root, files):
    """Every tracked file and every folder that holds one, relative to `root`: a path counts only if the
    repository has it, so a stale folder left on one machine (an empty `src/old/`) does not pass there and fail
    on a clean clone."""
    known = set()
    for f in files:
        rel = f.relative_to(root)
        known.add(rel.as_posix())
        known.update(p.as_posix() for p in rel.parents if p.as_posix() != ".")
    return known


def exists(root, known, bases, target):
    target = target.split("#", 1)[0].rstrip(".,;:")
    if not target:
        return True
    for b in bases:
        rel = os.path.relpath(os.path.normpath(b / target), root).replace(os.sep, "/").rstrip("/")
        # `examples/bench_mcap` names the example built from examples/bench_mcap.rs.
        if rel in known or rel + ".rs" in known or rel == ".":
            return True
    return False


SECTION = re.compile(r"((?:" + "|".join(re.escape(x) for x in TOP) + r")/[\w./-]*\.md|[A-Z][A-Z_]+\.md),? \"([^\"]+)\"")


def slug(heading):
    """GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped, spaces to `-`."""
    h = heading.strip().lower().replace("`", "")
    return re.sub(r"[^\w\- ]", "", h).replace(" ", "-")


_HEADINGS = {}


def headings(path):
    """The headings of a Markdown file (text without `#` and backticks); cached."""
    if path not in _HEADINGS:
        try:
            lines = path.read_text(encoding="utf-8").split("\n")
        except (OSError, UnicodeDecodeError):
            lines = []
        out, fence = [], False
        for line in lines:
            if line.startswith("```"):
                fence = not fence
            elif not fence and re.match(r"^#{1,6} ", line):
                out.append(line.lstrip("#").strip().replace("`", ""))
        _HEADINGS[path] = out
    return _HEADINGS[path]


def section_found(md_file, section):
    """A quoted section name matches a heading that contains it (case and backticks aside)."""
    want = section.lstrip("#").strip().replace("`", "").lower()
    return any(want in h.lower() for h in headings(md_file))


def anchor_found(md_file, anchor):
    return any(slug(h) == anchor for h in headings(md_file))


def refs_in_line(text, md):
    found = []
    if md:
        for m in MD_LINK.finditer(text):
            t = m.group(1)
            if not re.match(r"^[a-z][a-z0-9+.-]*:", t) and not t.startswith("#"):
                found.append(("link", t))
    for m in PATH.finditer(text):
        if text[m.end():m.end() + 1] in ("*", "$", "{", "<"):
            continue  # a pattern such as fixtures/highd/01_*.csv
        found.append(("path", m.group(1)))
    return found


def check(root):
    root = pathlib.Path(root).resolve()
    _HEADINGS.clear()
    dead = []
    files = tracked(root)
    known = known_paths(root, files)
    for f in files:
        if not f.is_file() or f.name == "check_links.py":
            continue
        md = f.suffix == ".md"
        if not md and f.suffix not in CODE_SUFFIXES:
            continue
        try:
            lines = f.read_text(encoding="utf-8").split("\n")
        except (UnicodeDecodeError, OSError):
            continue
        for i, line in enumerate(lines, 1):
            if md:
                text = line
            else:
                m = COMMENT[f.suffix].search(line)
                if not m:
                    continue
                text = m.group(1) if m.group(1) is not None else m.group(2)
            for kind, t in refs_in_line(text, md):
                t2 = t.split("#", 1)[0].split(":", 1)[0] if kind == "path" else t
                if PLACEHOLDER.search(t2) or t2.startswith(GENERATED) or "://" in t:
                    continue
                bases = [f.parent, root] if kind == "link" else [root, crate_root(root, f)]
                if not exists(root, known, bases, t2):
                    dead.append(f"{f.relative_to(root)}:{i}: {t}")
                elif kind == "link" and "#" in t and t.split("#", 1)[0].endswith(".md"):
                    page = t.split("#", 1)[0]
                    target = next((b / page for b in bases if (b / page).is_file()), None)
                    anchor = t.split("#", 1)[1]
                    if target is not None and not anchor_found(target, anchor):
                        dead.append(f"{f.relative_to(root)}:{i}: {t} (no such section)")
            for m in SECTION.finditer(text):
                target = root / m.group(1)
                if target.is_file() and not section_found(target, m.group(2)):
                    dead.append(f"{f.relative_to(root)}:{i}: {m.group(1)} \"{m.group(2)}\" (no such section)")
    return dead


def self_test():
    with tempfile.TemporaryDirectory() as d:
        r = pathlib.Path(d)
        (r / "docs").mkdir()
        (r / "src").mkdir()
        (r / "docs" / "a.md").write_text("# Top\n\nSee [b](b.md) and `src/lib.rs`, and [web](https://x.org).\n")
        (r / "docs" / "b.md").write_text("Back to [a](a.md#top); outputs in `reports/run/report.html`, `DIR/x.csv`.\n")
        (r / "src" / "lib.rs").write_text("//! Defined in docs/a.md.\nfn f() {} // see docs/b.md\n")
        assert check(r) == [], check(r)
        (r / "docs" / "b.md").write_text("Back to [a](a.md) and [gone](gone.md), see `docs/missing.md`.\n")
        (r / "src" / "lib.rs").write_text("//! Defined in docs/nowhere.md.\nlet s = \"docs/not-a-comment.md\";\n")
        (r / "src" / "old").mkdir()  # a stale empty folder on this machine only
        (r / "docs" / "a.md").write_text("# Top\n\n## Output sets\n\nSee [b](b.md), `src/lib.rs` and `src/old/`.\n"
                                         "Also [sets](a.md#output-sets), docs/a.md \"Output sets\", [x](a.md#nowhere) "
                                         "and docs/a.md \"Huge pages\".\n")
        got = check(r)
        want = ["docs/b.md:1: gone.md", "docs/b.md:1: docs/missing.md", "src/lib.rs:1: docs/nowhere.md",
                "docs/a.md:5: src/old/", "docs/a.md:6: a.md#nowhere (no such section)",
                "docs/a.md:6: docs/a.md \"Huge pages\" (no such section)"]
        assert sorted(got) == sorted(want), got
    print("check_links self-test: a planted dead link in Markdown, a dead path in Markdown and one in a code "
          "comment found, a path to a folder that holds no file, a dead anchor and a dead quoted section; live links, URLs, "
          "live anchors and sections, placeholders and run-time outputs passed")


def main(argv):
    if len(argv) > 1 and argv[1] == "--self-test":
        self_test()
        return 0
    root = pathlib.Path(argv[1]) if len(argv) > 1 else pathlib.Path(__file__).resolve().parent.parent
    dead = check(root)
    for d in dead:
        print(d)
    print(f"link check: {len(dead)} dead reference(s)" if dead else "link check: no dead references")
    return 1 if dead else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
