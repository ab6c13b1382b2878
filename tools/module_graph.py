#!/usr/bin/env python3
"""Module import graph of one Rust crate, and its cycles.

    python3 tools/module_graph.py crates/gp/src            # edges, then "no cycles" or the cycles
    python3 tools/module_graph.py crates/gp/src --files    # also the file-level graph's edges

Prints two graphs:

- the *module* graph: top-level modules of the crate (`dgp`, `svgp`, `model`, ...), an edge
  `a -> b` when some file of `a` names an item of `b` through `crate::` / `super::` paths;
- the *file* graph: one node per source file (`dgp::forward`, `svgp`, ...), the same edges at
  file resolution.

Exit status 1 when either graph has a cycle (a strongly connected component of more than one
node), 0 otherwise.

How paths are resolved (python3 standard library only, no Rust parser: comments, string literals
and doc comments are stripped first):

- every `use` tree and every inline `crate::a::b` / `super::x` / `self::x` path is resolved to the
  file that *defines* the item: when a module's file only re-exports a name (`pub use
  child::Name;`), the path goes on to `child`. So a child that imports `super::Name` depends on
  its parent's mod.rs only when Name is defined there, and on the sibling that defines it when
  mod.rs re-exports it.
- in a file that declares `mod child;`, `child::x` paths (in `use` or in code) are its child's.
- `mod child;` declarations are not imports (no edge parent -> child). A `pub use` whose name is
  not used anywhere else in the file is a *re-export* (the facade of a folder's mod.rs): printed
  with `(re-export)`, left out of the cycle search. A `use` whose name the file's code does use
  is a dependency, `pub` or not.
- `super::` inside an inline module (`#[cfg(test)] mod tests { use super::*; }`) is the file
  that holds it, so tests add no edge to their own file; `use super::*` in a child file is an
  edge to the parent's mod.rs.
"""

import os
import re
import sys
from collections import defaultdict

ITEM_RE = re.compile(
    r"\b(?:struct|enum|fn|trait|type|const|static|union|macro_rules!)\s+([A-Za-z_][A-Za-z0-9_]*)"
)
PATH_RE = re.compile(
    r"(?<![A-Za-z0-9_:])((?:crate|super|self)(?:\s*::\s*(?:[A-Za-z_][A-Za-z0-9_]*|\*))+)"
)


def strip_comments_and_strings(src):
    """Source text with comments and string / char literals blanked (newlines kept)."""
    out = []
    i, n = 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("//", i):
            j = src.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif src.startswith("/*", i):
            depth, j = 1, i + 2
            while j < n and depth:
                if src.startswith("/*", j):
                    depth, j = depth + 1, j + 2
                elif src.startswith("*/", j):
                    depth, j = depth - 1, j + 2
                else:
                    j += 1
            out.append("\n" * src.count("\n", i, j))
            i = j
        elif c == "r" and re.match(r'r#*"', src[i:i + 260]) and (i == 0 or not (src[i - 1].isalnum() or src[i - 1] == "_")):
            m = re.match(r'r(#*)"', src[i:])
            end = src.find('"' + m.group(1), i + len(m.group(0)))
            end = n if end < 0 else end + 1 + len(m.group(1))
            out.append('""' + "\n" * src.count("\n", i, end))
            i = end
        elif c == '"':
            j = i + 1
            while j < n and src[j] != '"':
                j += 2 if src[j] == "\\" else 1
            out.append('""' + "\n" * src.count("\n", i, j))
            i = j + 1
        elif c == "'":
            # char literal ('a', '\n', '\u{..}') vs lifetime ('a)
            m = re.match(r"'(\\.[^']*|[^'\\])'", src[i:i + 12])
            if m:
                out.append("' '")
                i += len(m.group(0))
            else:
                out.append(c)
                i += 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def module_of(src_dir, path):
    """Module path (tuple of segments) of a file; () is the crate root."""
    rel = os.path.relpath(path, src_dir)[:-3].split(os.sep)
    if rel[-1] in ("lib", "main") and len(rel) == 1:
        return ()
    if rel[-1] == "mod":
        rel = rel[:-1]
    return tuple(rel)


def split_use_tree(tree):
    """`a::{b, c::{d, e as f}, *}` -> [(['a','b'], 'b'), (['a','c','d'], 'd'), (['a','c','e'], 'f'), (['a','*'], '*')]."""
    tree = re.sub(r"\s+", " ", tree).strip()
    out = []

    def rec(prefix, t):
        t = t.strip()
        if not t:
            return
        if "{" in t and t.endswith("}"):
            head, body = t.split("{", 1)
            head = [s for s in head.strip().rstrip(":").split("::") if s.strip()]
            body = body[:-1]
            parts, depth, cur = [], 0, ""
            for ch in body:
                if ch == "," and depth == 0:
                    parts.append(cur)
                    cur = ""
                    continue
                depth += ch == "{"
                depth -= ch == "}"
                cur += ch
            parts.append(cur)
            for p in parts:
                rec(prefix + [h.strip() for h in head], p)
            return
        alias = None
        m = re.match(r"(.*)\s+as\s+([A-Za-z_][A-Za-z0-9_]*)$", t)
        if m:
            t, alias = m.group(1), m.group(2)
        segs = [s.strip() for s in t.split("::") if s.strip()]
        segs = prefix + segs
        if segs and segs[-1] == "self":
            segs = segs[:-1]
        name = alias or (segs[-1] if segs else "")
        out.append((segs, name))

    rec([], tree)
    return out


def blank_variant_names(code):
    """`code` with the variant names of every `enum` blanked: `Scale { .. }` in `enum Spec` is
    not a use of the type `Scale`."""
    out = list(code)
    for m in re.finditer(r"\benum\s+[A-Za-z_][A-Za-z0-9_]*[^{;]*\{", code):
        depth, j, expect = 1, m.end(), True
        while j < len(code) and depth:
            c = code[j]
            if c in "({[":
                if c == "[" and depth == 1 and code[j - 1] == "#":
                    pass  # attribute: still expecting a variant name after it
                elif depth == 1:
                    expect = False
                depth += 1
            elif c in ")}]":
                depth -= 1
            elif c == "," and depth == 1:
                expect = True
            elif expect and depth == 1 and (c.isalpha() or c == "_"):
                k = j
                while k < len(code) and (code[k].isalnum() or code[k] == "_"):
                    out[k] = " "
                    k += 1
                expect = False
                j = k
                continue
            j += 1
    return "".join(out)


class File:
    def __init__(self, src_dir, path):
        self.path = path
        self.module = module_of(src_dir, path)
        self.code = strip_comments_and_strings(open(path, encoding="utf-8").read())
        self.inline = self._inline_spans()
        self.uses = []  # (segments, local name, is_pub, span start, span end, inline module depth)
        for m in re.finditer(r"\b(pub(?:\s*\([^)]*\))?\s+)?use\s+([^;]+);", self.code):
            depth = self.depth_at(m.start())
            for segs, name in split_use_tree(m.group(2)):
                self.uses.append((segs, name, bool(m.group(1)), m.start(), m.end(), depth))
        self.defined = set(ITEM_RE.findall(self.code))
        self.submods = set(re.findall(r"\bmod\s+([A-Za-z_][A-Za-z0-9_]*)\s*;", self.code))

    def _inline_spans(self):
        spans = []
        for m in re.finditer(r"\bmod\s+[A-Za-z_][A-Za-z0-9_]*\s*\{", self.code):
            depth, j = 1, m.end()
            while j < len(self.code) and depth:
                depth += self.code[j] == "{"
                depth -= self.code[j] == "}"
                j += 1
            spans.append((m.start(), j))
        return spans

    def depth_at(self, pos):
        return sum(1 for a, b in self.inline if a <= pos < b)

    def reexports(self):
        """name -> segments of every `use` at file level (what `this_module::name` resolves through)."""
        return {name: segs for segs, name, _, _, _, d in self.uses if d == 0 and name != "*"}


class Crate:
    def __init__(self, src_dir):
        self.files = {}
        for root, _, names in os.walk(src_dir):
            for nm in sorted(names):
                if nm.endswith(".rs"):
                    f = File(src_dir, os.path.join(root, nm))
                    self.files[f.module] = f

    def absolute(self, module, depth, segs):
        """Absolute segments of a path written in `module` at inline depth `depth`."""
        segs = list(segs)
        if not segs:
            return None
        if segs[0] == "crate":
            return segs[1:]
        base = list(module)
        if segs[0] == "self":
            return base + segs[1:]
        if depth == 0 and segs[0] in self.files[module].submods:
            return base + segs  # `child::x` in the file that declares `mod child;`
        if segs[0] == "super":
            ups = 0
            while segs and segs[0] == "super":
                ups += 1
                segs = segs[1:]
            ups -= depth  # the first `super`s leave inline modules of this same file
            if ups <= 0:
                return base + segs
            return base[: len(base) - ups] + segs
        return None  # external crate or a name in scope

    def resolve(self, segs, seen=None):
        """The module (file) that defines the item at absolute path `segs`."""
        seen = seen or set()
        mod = ()
        i = 0
        while i < len(segs) and tuple(segs[: i + 1]) in self.files:
            mod = tuple(segs[: i + 1])
            i += 1
        rest = segs[i:]
        if not rest or rest[0] == "*":
            return mod
        name = rest[0]
        f = self.files[mod]
        if name in f.defined:
            return mod
        rex = f.reexports().get(name)
        key = (mod, name)
        if rex is not None and key not in seen:
            seen.add(key)
            target = self.absolute(mod, 0, rex)
            if target is not None:
                return self.resolve(target + rest[1:], seen)
        return mod

    def edges(self):
        """{(from, to): kind}, kind 'use' or 're-export'."""
        out = {}
        for mod, f in self.files.items():
            use_spans = [(a, b) for _, _, _, a, b, _ in f.uses]
            use_spans += [m.span() for m in re.finditer(r"\bmod\s+[A-Za-z_][A-Za-z0-9_]*\s*;", f.code)]
            body = list(f.code)
            for a, b in use_spans:
                for k in range(a, b):
                    if body[k] != "\n":
                        body[k] = " "
            body = blank_variant_names("".join(body))
            for segs, name, is_pub, _, _, depth in f.uses:
                target = self.absolute(mod, depth, segs)
                if target is None:
                    continue
                dst = self.resolve(target)
                if dst == mod:
                    continue
                used = name == "*" or re.search(r"\b" + re.escape(name) + r"\b", body)
                kind = "use" if (used or not is_pub or depth > 0) else "re-export"
                if out.get((mod, dst)) != "use":
                    out[(mod, dst)] = kind
            sub = "|".join(sorted(f.submods))
            child_re = re.compile(
                r"(?<![A-Za-z0-9_:])((?:" + sub + r")(?:\s*::\s*(?:[A-Za-z_][A-Za-z0-9_]*|\*))+)"
            ) if sub else None
            found = list(PATH_RE.finditer(body))
            if child_re:
                found += [m for m in child_re.finditer(body) if f.depth_at(m.start()) == 0]
            for m in found:
                segs = [s.strip() for s in m.group(1).split("::")]
                target = self.absolute(mod, f.depth_at(m.start()), segs)
                if target is None:
                    continue
                dst = self.resolve(target)
                if dst != mod:
                    out[(mod, dst)] = "use"
        return out


def name(mod):
    return "::".join(mod) if mod else "crate"


def cycles(nodes, adj):
    """Strongly connected components with more than one node (Tarjan)."""
    index, low, stack, on, comps = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(adj.get(v, ())):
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
            if len(comp) > 1:
                comps.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return comps


def report(title, edges, show):
    nodes = {a for a, _ in edges} | {b for _, b in edges}
    adj = defaultdict(set)
    for (a, b), kind in edges.items():
        if kind == "use":
            adj[a].add(b)
    if show:
        print(f"# {title}: {sum(1 for k in edges.values() if k == 'use')} edges")
        for (a, b), kind in sorted(edges.items()):
            print(f"{a} -> {b}" + ("  (re-export)" if kind != "use" else ""))
    comps = cycles(nodes, adj)
    for c in comps:
        print(f"CYCLE in the {title}: {' <-> '.join(c)}")
    return comps


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        print(__doc__)
        return 2
    crate = Crate(args[0])
    file_edges = {(name(a), name(b)): k for (a, b), k in crate.edges().items()}
    top = {}
    for (a, b), k in crate.edges().items():
        ta, tb = name(a[:1]), name(b[:1])
        if ta != tb and top.get((ta, tb)) != "use":
            top[(ta, tb)] = k
    bad = report("module graph", top, True)
    bad += report("file graph", file_edges, "--files" in argv)
    if not bad:
        print("no cycles")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
