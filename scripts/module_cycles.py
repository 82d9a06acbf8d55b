#!/usr/bin/env python3
"""Lists import cycles between the modules (files) of each crate in the workspace.

An edge A -> B means file A names module B in a `use` or a path (`crate::b::..`, `super::b`,
`self::b`); `mod b;` declarations are not edges. Exit 1 and print each cycle (strongly connected
component) when there is one. Usage: scripts/module_cycles.py [CRATE_SRC_DIR ...]
(default: src fmu/src viewer/src cli/src where present).
"""
import re
import sys
from pathlib import Path

PATH = re.compile(r'\b(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)+)')
USE_GROUP = re.compile(r'\buse\s+(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)*)::\{([^;]*)\};', re.S)


def strip(code):
    # Unit tests may use anything; only the module's own code counts.
    code = re.split(r'#\[cfg\(test\)\]\s*(?:pub\s+)?mod\s+\w+\s*\{', code)[0]
    code = re.sub(r'//[^\n]*', '', code)
    code = re.sub(r'/\*.*?\*/', '', code, flags=re.S)
    code = re.sub(r'"(?:[^"\\]|\\.)*"', '""', code)
    return code


def module_of(root, f):
    rel = f.relative_to(root).with_suffix('')
    parts = list(rel.parts)
    if parts[-1] in ('mod', 'lib', 'main'):
        parts = parts[:-1]
    if parts and parts[0] == 'bin':
        return None
    return tuple(parts)


def graph(root):
    mods = {}
    for f in root.rglob('*.rs'):
        m = module_of(root, f)
        if m is not None:
            mods[m] = f
    edges = {m: set() for m in mods}

    def resolve(base, names):
        path = list(base) + names
        while path and tuple(path) not in mods:
            path.pop()
        return tuple(path)

    for m, f in mods.items():
        code = strip(f.read_text())
        # A file's own module for `self`, its parent for `super` (lib.rs/mod.rs are their dir).
        here = m
        refs = []
        for g in USE_GROUP.finditer(code):
            head, prefix, inner = g.group(1), g.group(2), g.group(3)
            base = [p for p in prefix.split('::') if p]
            for item in re.split(r',', re.sub(r'\{[^}]*\}', '', inner)):
                item = item.strip().split(' as ')[0].strip()
                if item:
                    refs.append((head, base + [p for p in item.split('::') if p]))
        for p in PATH.finditer(code):
            refs.append((p.group(1), [x for x in p.group(2).split('::') if x]))
        for head, names in refs:
            if head == 'crate':
                start = ()
            elif head == 'self':
                start = here
            else:
                start = here[:-1]
                while names and names[0] == 'super':
                    names = names[1:]
                    start = start[:-1]
            target = resolve(start, names)
            if target != m and target in mods and target != ():
                # an ancestor is named only through its items: the edge goes to the ancestor
                edges[m].add(target)
    return mods, edges


def cycles(edges):
    index, low, on, stack, out, n = {}, {}, set(), [], [], [0]

    def visit(v):
        index[v] = low[v] = n[0]
        n[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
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
    for v in edges:
        if v not in index:
            visit(v)
    return out


def main():
    roots = [Path(a) for a in sys.argv[1:]] or [
        Path(p) for p in ('src', 'fmu/src', 'viewer/src', 'cli/src') if Path(p).is_dir()
    ]
    bad = 0
    for root in roots:
        mods, edges = graph(root)
        found = cycles(edges)
        n_edges = sum(len(e) for e in edges.values())
        print(f'{root}: {len(mods)} modules, {n_edges} edges, {len(found)} cycles')
        for c in found:
            bad += 1
            print('  cycle: ' + ', '.join('::'.join(m) or 'crate' for m in c))
            for m in c:
                inside = sorted('::'.join(t) for t in edges[m] if t in c)
                print(f'    {"::".join(m)} -> {", ".join(inside)}')
    return 1 if bad else 0


if __name__ == '__main__':
    sys.exit(main())
