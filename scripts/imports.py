#!/usr/bin/env python3
"""The crate's import picture from its `crate::`, `super::` and `self::` paths: which top-level
modules and which files use which, the circles among them (strongly connected components of more
than one node) and the arrows that point up the declared layers.

    python3 scripts/imports.py [SRC]            # summary: circles and upward arrows
    python3 scripts/imports.py [SRC] --edges    # also every edge, with one place that makes it

A path counts wherever it appears in code (a `use` tree, `crate::x::f()` in an expression, a
`crate::m!` call of an exported macro, which points to the file defining it; a doc link is not code
and is skipped with the comments). A file's module is its place under src/
(src/agent/native.rs is crate::agent::native, src/agent/mod.rs is crate::agent); a path names the
deepest file module it reaches, so `crate::agent::ppo::PpoConfig` is an arrow to src/agent/ppo.rs
and `crate::agent::NativeNet` (a re-export) one to src/agent/mod.rs. A file's arrows to its own
module's mod.rs (a child using what its parent re-exports) count like any other.

Layers, lowest first: a module may use modules of its own layer or lower ones; an arrow to a higher
layer is an upward arrow. Within one top-level module, files are not layered, only circles count.
"""
import re
import sys
from collections import defaultdict
from pathlib import Path

# Lowest first. A module not listed is reported as such (add it where it belongs).
LAYERS = [
    ["fonts", "fsutil", "interrupt", "machine", "memory", "progress", "yaml"],
    ["params", "table", "snapshot", "tensorboard"],
    ["schemas", "maze"],
    ["aux_tasks"],
    ["envs"],
    ["agent", "analysis", "readers"],
    ["pipeline"],
    ["report"],
    ["stages"],
    ["bench", "cli"],
]


def layer_of(module):
    for i, names in enumerate(LAYERS):
        if module in names:
            return i
    return None


def strip_comments(text):
    """The code of `text`: comments, string literals and char literals blanked (lines kept)."""
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("\n" * text[i:j].count("\n"))
            i = j
        elif c == "r" and re.match(r'r#*"', text[i:i + 10]) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            hashes = re.match(r'r(#*)"', text[i:]).group(1)
            end = '"' + hashes
            j = text.find(end, i + 2 + len(hashes))
            j = n if j < 0 else j + len(end)
            out.append("\n" * text[i:j].count("\n"))
            i = j
        elif c == '"':
            j = i + 1
            while j < n and text[j] != '"':
                j += 2 if text[j] == "\\" else 1
            out.append("\n" * text[i:j + 1].count("\n"))
            i = j + 1
        elif c == "'" and re.match(r"'(\\.|[^\\'])'", text[i:i + 4]):
            m = re.match(r"'(\\.|[^\\'])'", text[i:i + 4])
            i += len(m.group(0))
        else:
            out.append(c)
            i += 1
    return "".join(out)


IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def parse_tree(code, i):
    """The paths of the use tree or path starting at `code[i]`: a list of segment lists."""
    m = IDENT.match(code, i)
    if code.startswith("{", i):
        paths, i = [], i + 1
        while True:
            while i < len(code) and code[i] in " \t\r\n,":
                i += 1
            if i >= len(code) or code[i] == "}":
                return paths, i + 1
            sub, i = parse_tree(code, i)
            paths.extend(sub)
    if not m:
        return [[]], i
    seg, i = m.group(0), m.end()
    if code.startswith("::", i):
        rest, i = parse_tree(code, i + 2)
        return [[seg] + r for r in rest], i
    return [[seg]], i


def module_of(path, src):
    rel = path.relative_to(src).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] in ("mod", "lib", "main"):
        parts = parts[:-1]
    return parts


def collect(src):
    files = sorted(p for p in src.rglob("*.rs"))
    modules = {tuple(module_of(p, src)): p for p in files if p.name != "main.rs"}
    # `#[macro_export]` macros live at the crate root by name: `crate::table_schema!` is an arrow
    # to the file that defines it.
    for p in files:
        for m in re.finditer(r"#\[macro_export\]\s*macro_rules!\s*([A-Za-z_][A-Za-z0-9_]*)", p.read_text()):
            modules.setdefault((m.group(1),), p)
    refs = defaultdict(dict)  # file -> {target file: line}
    for p in files:
        if p.name == "main.rs":
            continue
        code = strip_comments(p.read_text())
        here = module_of(p, src)
        # `super::` from a mod.rs or a file names the module containing this file's module.
        for m in re.finditer(r"(?<![A-Za-z0-9_:])(crate|super|self)::", code):
            for path, _ in [parse_tree(code, m.end())]:
                for segs in path:
                    if m.group(1) == "crate":
                        full = segs
                    elif m.group(1) == "super":
                        ups = 1
                        while segs and segs[0] == "super":
                            segs, ups = segs[1:], ups + 1
                        full = here[: len(here) - ups] + segs
                    else:
                        full = here + segs
                    target = None
                    for k in range(len(full), 0, -1):
                        if tuple(full[:k]) in modules:
                            target = modules[tuple(full[:k])]
                            break
                    if target is None or target == p:
                        continue
                    line = code[:m.start()].count("\n") + 1
                    refs[p].setdefault(target, line)
    return files, refs


def top(path, src):
    parts = module_of(path, src)
    return parts[0] if parts else "lib"


def sccs(nodes, edges):
    """Tarjan's strongly connected components of more than one node, each sorted."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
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
                out.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in sorted(nodes):
        if v not in index:
            visit(v)
    return sorted(out)


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    src = Path(args[0] if args else Path(__file__).resolve().parent.parent / "src")
    files, refs = collect(src)
    rel = lambda p: str(p.relative_to(src.parent))

    top_edges = defaultdict(dict)
    for f, targets in refs.items():
        for t, line in targets.items():
            a, b = top(f, src), top(t, src)
            if a != b and a != "lib" and b != "lib":
                top_edges[a].setdefault(b, f"{rel(f)}:{line}")
    tops = sorted({top(f, src) for f in files if f.name != "main.rs"} - {"lib"})

    print(f"{len(tops)} top-level modules, {sum(len(v) for v in top_edges.values())} arrows between them")
    cycles = sccs(tops, {a: set(b) for a, b in top_edges.items()})
    print(f"circles of top-level modules: {len(cycles)} ({sum(len(c) for c in cycles)} modules in them)")
    for c in cycles:
        inner = [f"{a} → {b} ({top_edges[a][b]})" for a in c for b in c if b in top_edges.get(a, {})]
        print(f"  {' ⇄ '.join(c)}")
        for e in inner:
            print(f"      {e}")

    file_nodes = [f for f in files if f.name != "main.rs"]
    file_cycles = sccs(file_nodes, {f: set(t) for f, t in refs.items()})
    print(f"circles of files: {len(file_cycles)} ({sum(len(c) for c in file_cycles)} files in them)")
    for c in file_cycles:
        print(f"  {' ⇄ '.join(rel(f) for f in c)}")

    unlisted = [m for m in tops if layer_of(m) is None]
    if unlisted:
        print(f"modules in no layer (scripts/imports.py LAYERS): {', '.join(unlisted)}")
    upward = []
    for a in sorted(top_edges):
        for b, where in sorted(top_edges[a].items()):
            la, lb = layer_of(a), layer_of(b)
            if la is not None and lb is not None and lb > la:
                upward.append(f"{a} → {b} ({where})")
    print(f"upward arrows between layers: {len(upward)}")
    for u in upward:
        print(f"  {u}")

    if "--edges" in sys.argv:
        print("arrows between top-level modules:")
        for a in sorted(top_edges):
            for b, where in sorted(top_edges[a].items()):
                print(f"  {a} → {b} ({where})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
