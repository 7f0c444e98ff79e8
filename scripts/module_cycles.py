#!/usr/bin/env python3
"""Import circles between the files of src/: the strongly connected components of the file-level import graph.

    python3 scripts/module_cycles.py [--edges] [SRC]     SRC: the crate's source folder (default: src/ of this
                                                          repository); --edges also lists the imports inside each
                                                          circle (`a.rs -> b.rs: Name, Other`)
    python3 scripts/module_cycles.py --self-test          the parser and the components on a scratch tree

A file imports another when its code names an item of the other by a path: `use crate::…`, `use super::…`,
`use self::…` or `use child::…` (every leaf of a `use` tree), and paths in code (`crate::a::b::f()`,
`super::x::T`, `child::f()`, `alias::f()` after `use …::module`). A module path maps to its file (`a/b.rs` or
`a/b/mod.rs`; an item path to the file of its longest module prefix), and a name a file re-exports (`pub use`,
`pub(crate) use`) to the file that defines it. Not counted: comments and strings, `mod x;` declarations,
test-only code (`#[cfg(test)]` items, such as `mod tests { … }` bodies, test-only `use`s and files declared by
`#[cfg(test)] mod x;`), files named `tests.rs` or `*_tests.rs`, and `main.rs` (the binary, another crate).
Prints each component of more than one file (its files, sorted), then `N circle(s)`; exit status 0 either way.
"""

import os
import pathlib
import re
import sys
import tempfile

IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
CFG_TEST = re.compile(r"#\[cfg\(test\)\]")
MOD_DECL = re.compile(r"(#\[cfg\(test\)\]\s*(?:#\[[^\]]*\]\s*)*)?(?:pub(?:\([^)]*\))?\s+)?mod\s+(" + IDENT + r")\s*;")
USE = re.compile(r"\b(pub(?:\([^)]*\))?\s+)?use\s+([^;]*);")
CODE_PATH = re.compile(r"(?<![A-Za-z0-9_:])((?:" + IDENT + r"::)+" + IDENT + r")")


def strip(text):
    """The code without comments, string and char literals (each replaced by a space, newlines kept)."""
    out, i, n = [], 0, len(text)
    char_lit = re.compile(r"'(\\(x[0-9a-fA-F]{2}|u\{[0-9a-fA-F]+\}|.)|[^\\'\n])'")
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = n if j < 0 else j
        elif text.startswith("/*", i):
            depth, i = 1, i + 2
            while i < n and depth:
                if text.startswith("/*", i):
                    depth, i = depth + 1, i + 2
                elif text.startswith("*/", i):
                    depth, i = depth - 1, i + 2
                else:
                    out.append("\n" if text[i] == "\n" else "")
                    i += 1
            out.append(" ")
        elif c == "r" and re.match(r"r#*\"", text[i:i + 260]) and (i == 0 or not re.match(r"\w", text[i - 1])):
            hashes = re.match(r"r(#*)\"", text[i:]).group(1)
            end = text.find('"' + hashes, i + 2 + len(hashes))
            end = n if end < 0 else end + 1 + len(hashes)
            out.append(" " + "\n" * text.count("\n", i, end))
            i = end
        elif c == '"' or (c == "b" and text.startswith('b"', i) and (i == 0 or not re.match(r"\w", text[i - 1]))):
            j = i + (2 if c == "b" else 1)
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append(" " + "\n" * text.count("\n", i, j))
            i = j + 1
        elif c == "'" and (m := char_lit.match(text, i)):
            out.append(" ")
            i = m.end()
        else:
            out.append(c)
            i += 1
    return "".join(out)


def item_end(code, start):
    """The end of the item starting at `start`: its `;` or the brace closing its body, whichever comes first."""
    depth_paren = 0
    i = start
    while i < len(code):
        c = code[i]
        if c in "([":
            depth_paren += 1
        elif c in ")]":
            depth_paren -= 1
        elif c == ";" and depth_paren == 0:
            return i + 1
        elif c == "{":
            depth = 0
            while i < len(code):
                if code[i] == "{":
                    depth += 1
                elif code[i] == "}":
                    depth -= 1
                    if depth == 0:
                        return i + 1
                i += 1
            return len(code)
        i += 1
    return len(code)


def without_test_items(code):
    """`code` with every `#[cfg(test)]` item removed (newlines kept); returns it and the test-only `mod x;` names."""
    test_mods = set()
    while m := CFG_TEST.search(code):
        j = m.end()
        while True:  # further attributes of the same item
            k = re.match(r"\s*#\[", code[j:])
            if not k:
                break
            depth, j = 0, j + k.end() - 1
            while j < len(code):
                depth += {"[": 1, "]": -1}.get(code[j], 0)
                j += 1
                if depth == 0:
                    break
        end = item_end(code, j)
        d = re.match(r"\s*(?:pub(?:\([^)]*\))?\s+)?mod\s+(" + IDENT + r")\s*;", code[j:end])
        if d:
            test_mods.add(d.group(1))
        code = code[:m.start()] + "\n" * code.count("\n", m.start(), end) + code[end:]
    return code, test_mods


def use_paths(tree):
    """The leaf paths of a `use` tree (`a::{b, c::{d@e}, self}` -> a::b, a::c::d@e, a); `@` stands for ` as `."""
    tree = re.sub(r"\s+", "", tree)

    def split_top(s):
        parts, depth, cur = [], 0, ""
        for ch in s:
            if ch == "," and depth == 0:
                parts.append(cur)
                cur = ""
                continue
            depth += {"{": 1, "}": -1}.get(ch, 0)
            cur += ch
        if cur:
            parts.append(cur)
        return parts

    def walk(prefix, s):
        if "{" in s:
            head, body = s.split("{", 1)
            head = head.rstrip(":")
            base = prefix + ([p for p in head.split("::") if p] if head else [])
            for part in split_top(body[:-1] if body.endswith("}") else body):
                yield from walk(base, part)
            return
        segs = [p for p in s.split("::") if p]
        if segs and segs[-1] == "self":
            segs = segs[:-1]
        path = prefix + segs
        if path:
            yield path

    yield from walk([], tree)


def use_paths_spaced(tree):
    """The leaf paths of a `use` tree with the name each one takes (`a::{b, c::{d as e}}` -> (a::b, b), (a::c::d, e))."""
    for path in use_paths(re.sub(r"\s+as\s+", "@", tree)):
        name, _, alias = path[-1].partition("@")
        yield path[:-1] + [name], alias or name


class Crate:
    def __init__(self, src):
        self.src = pathlib.Path(src)
        self.files = {}  # module path (tuple) -> file (relative str)
        self.code = {}  # file -> stripped code without test items
        self.children = {}  # file -> child module names
        self.reexports = {}  # file -> {name: absolute path}
        self.excluded = set()
        self._load()

    def _module_of(self, rel):
        parts = list(pathlib.PurePosixPath(rel).with_suffix("").parts)
        if parts[-1] in ("mod", "lib"):
            parts = parts[:-1]
        return tuple(parts)

    def _load(self):
        rels = sorted(str(p.relative_to(self.src).as_posix()) for p in self.src.rglob("*.rs"))
        test_only = set()
        for rel in rels:
            if rel == "main.rs" or rel.endswith("/main.rs") and rel.startswith("bin/"):
                continue
            name = pathlib.PurePosixPath(rel).name
            if name == "tests.rs" or name.endswith("_tests.rs"):
                self.excluded.add(rel)
                continue
            text = (self.src / rel).read_text(encoding="utf-8")
            code, test_mods = without_test_items(strip(text))
            mod = self._module_of(rel)
            for t in test_mods:
                test_only.add(mod + (t,))
            self.files[mod] = rel
            self.code[rel] = code
            self.children[rel] = {m.group(2) for m in MOD_DECL.finditer(code) if not m.group(1)}
        # Files declared test-only, and everything below them.
        for mod, rel in list(self.files.items()):
            if any(mod[:len(t)] == t for t in test_only):
                del self.files[mod]
                del self.code[rel]
                self.excluded.add(rel)
        self.module_of_file = {rel: mod for mod, rel in self.files.items()}
        for rel, code in self.code.items():
            self.reexports[rel] = {}
            for m in USE.finditer(code):
                if m.group(1):
                    for path, name in use_paths_spaced(m.group(2)):
                        a = self.absolute(rel, path, {})
                        if a:
                            self.reexports[rel][name] = a

    def absolute(self, rel, segs, aliases):
        """The absolute module path of `segs` as written in file `rel`, `None` for another crate's."""
        mod = list(self.module_of_file[rel])
        first = segs[0]
        if first == "crate":
            return list(segs[1:])
        if first in ("super", "self"):
            i = 0
            while i < len(segs) and segs[i] in ("super", "self"):
                if segs[i] == "super":
                    mod = mod[:-1]
                i += 1
            return mod + list(segs[i:])
        if first in self.children.get(rel, ()):
            return mod + list(segs)
        if first in aliases:
            return aliases[first] + list(segs[1:])
        return None

    def file_of(self, path, depth=0):
        """The file defining the item or module at absolute `path` (re-exports followed), `None` if unknown."""
        for k in range(len(path), -1, -1):
            rel = self.files.get(tuple(path[:k]))
            if rel is None:
                continue
            rest = path[k:]
            if rest and depth < 16 and rest[0] in self.reexports.get(rel, {}):
                target = self.reexports[rel][rest[0]] + rest[1:]
                if target != path:
                    return self.file_of(target, depth + 1) or rel
            return rel
        return None

    def edges(self):
        """`{(a, b): set(names)}`: file a names an item of file b."""
        out = {}
        for rel, code in self.code.items():
            aliases = {}
            found = []
            for m in USE.finditer(code):
                for path, name in use_paths_spaced(m.group(2)):
                    a = self.absolute(rel, path, {})
                    if a is None:
                        continue
                    found.append((a, path[-1]))
                    if tuple(a) in self.files:
                        aliases[name] = a
            # Code paths (the `use` statements blanked so their paths are not read twice).
            body = USE.sub(lambda m: " " * len(m.group(0)), code)
            for m in CODE_PATH.finditer(body):
                segs = m.group(1).split("::")
                a = self.absolute(rel, segs, aliases)
                if a is not None:
                    found.append((a, segs[-1]))
            for a, name in found:
                target = self.file_of(a)
                if target and target != rel:
                    out.setdefault((rel, target), set()).add(name)
        return out


def components(nodes, edges):
    """Tarjan's strongly connected components of the graph."""
    succ = {n: [] for n in nodes}
    for a, b in edges:
        succ[a].append(b)
    index, low, on, stack, comps = {}, {}, set(), [], []
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in succ[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            comps.append(sorted(comp))

    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return sorted(c for c in comps if len(c) > 1)


def folder_graphs(files, edges):
    """Per folder: its entries (its own files, each subfolder as one `name/` entry) and the imports between them."""
    folders = {str(pathlib.PurePosixPath(f).parent) for f in files}
    for f in list(folders):  # every ancestor is a folder too (a folder of subfolders only)
        p = pathlib.PurePosixPath(f)
        folders.update(str(a) for a in p.parents)
    out = {}
    for d in sorted(folders):
        prefix = "" if d == "." else d + "/"

        def entry(f):
            if not f.startswith(prefix):
                return None
            head, sep, _ = f[len(prefix):].partition("/")
            return head + sep

        nodes = {entry(f) for f in files} - {None}
        es = {}
        for (a, b), names in edges.items():
            ea, eb = entry(a), entry(b)
            if ea and eb and ea != eb:
                es.setdefault((ea, eb), set()).update(f"{a} -> {b}: {n}" for n in names)
        out[prefix] = (nodes, es)
    return out


def report(src, show_edges, whole):
    crate = Crate(src)
    edges = crate.edges()
    found = []
    if whole:
        for c in components(crate.code.keys(), edges):
            found.append(("", c, {k: {f"{k[0]} -> {k[1]}: {n}" for n in v} for k, v in edges.items()}))
    else:
        for prefix, (nodes, es) in folder_graphs(crate.code.keys(), edges).items():
            for c in components(nodes, es):
                found.append((prefix, c, es))
    for prefix, c, es in found:
        print(f"{prefix or 'src/'}: " + " <-> ".join(c) if prefix or not whole else " <-> ".join(c))
        if show_edges:
            for a in c:
                for b in c:
                    for line in sorted(es.get((a, b), ())):
                        print(f"    {line}")
    print(f"{len(found)} circle(s)")
    return found


def self_test():
    with tempfile.TemporaryDirectory() as d:
        root = pathlib.Path(d)
        files = {
            "lib.rs": "pub mod a;\npub mod b;\n",
            "a/mod.rs": "mod x;\nmod y;\n#[cfg(test)]\nmod z;\npub use x::Thing;\n",
            "a/x.rs": "use super::y::Other; // crate::b::Nope\nlet s = \"crate::b::Str\";\n",
            "a/y.rs": "pub struct Other;\nfn f() { crate::a::Thing::new(); }\n",
            "a/z.rs": "use crate::b::B;\n",
            "b.rs": "pub struct B;\n#[cfg(test)]\nmod tests { use crate::a::Thing; }\n"
                    "#[cfg(test)]\nuse crate::a::x::T;\n",
        }
        for rel, text in files.items():
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            (root / rel).write_text(text)
        crate = Crate(root)
        edges = crate.edges()
        assert ("a/x.rs", "a/y.rs") in edges, edges
        assert ("a/y.rs", "a/x.rs") in edges, edges  # through the re-export of a/mod.rs
        assert not any(b == "b.rs" for _, b in edges), edges  # comment, string, test module, test-only file
        assert not any(a == "b.rs" for a, _ in edges), edges
        assert components(crate.code.keys(), edges) == [["a/x.rs", "a/y.rs"]]
        assert list(use_paths_spaced("a::{b, c::{d as e}, self}")) == [
            (["a", "b"], "b"), (["a", "c", "d"], "e"), (["a"], "a")]
    print("self-test passed")


def main(argv):
    args = [a for a in argv if not a.startswith("--")]
    if "--self-test" in argv:
        self_test()
        return 0
    src = args[0] if args else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "src")
    report(src, "--edges" in argv, "--whole" in argv)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
