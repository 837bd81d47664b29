"""The package's import graph with function-level imports included, and its cycles.

Walks every ``import`` and ``from ... import`` node of gyroctl's files with ``ast``
(imports inside functions included; ``if TYPE_CHECKING:`` blocks skipped, since they
never run), resolves each to a gyroctl module, and prints the strongly connected
components of more than one module (the cycles), the number of function-level imports
and of those that import a module already imported at the top of the same file.
The package root (``gyroctl/__init__.py``, which re-exports the public API lazily) and
``gyroctl/_lazy.py`` are left out: they sit outside the layers.

It then lists every function-level import (of any module, gyroctl's or not) that lacks
a ``# deferred:`` comment (issue 20: an import stays inside a function only where it
defers a heavy dependency, and says which). The comment sits on the import's own line
or in the comment lines just above it; one comment above a run of imports covers the
whole run.

Exit status 1 when there is a cycle or an uncommented function-level import (CI runs
it). Files listed in ``BEING_EDITED`` only get a warning.

    python scripts/import_cycles.py [--verbose]
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "gyroctl"
OUTSIDE = {"gyroctl", "gyroctl._lazy", "gyroctl._console"}
# Files whose function-level imports are reported as warnings, not errors, while they
# are being rewritten on another branch; empty this set once that branch is merged.
BEING_EDITED: set[str] = set()
MARK = "# deferred:"


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """(node, at_top) for every import node that runs, skipping TYPE_CHECKING blocks."""

    def walk(node, top):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.orelse:
                    yield from walk(ast.Module(body=[sub], type_ignores=[]), top)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, top
            inner = top and not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef,
                                                   ast.ClassDef, ast.Lambda))
            yield from walk(child, inner)

    yield from walk(tree, True)


def graph(modules: set[str], files: dict[str, Path]):
    edges: dict[str, set[str]] = {m: set() for m in modules}
    function_level = already = 0
    for mod, path in files.items():
        is_pkg = path.name == "__init__.py"
        base = mod.split(".") if is_pkg else mod.split(".")[:-1]
        top_targets: set[str] = set()
        inner: list[set[str]] = []
        for node, top in _imports(ast.parse(path.read_text(encoding="utf-8"))):
            targets: set[str] = set()
            if isinstance(node, ast.Import):
                for alias in node.names:
                    targets.add(alias.name)
            else:
                if node.level:
                    prefix = base[:len(base) - node.level + 1]
                    stem = ".".join(prefix + ([node.module] if node.module else []))
                else:
                    stem = node.module or ""
                for alias in node.names:
                    targets.add(f"{stem}.{alias.name}" if f"{stem}.{alias.name}" in modules
                                else stem)
            resolved = set()
            for t in targets:
                while t and t not in modules:
                    t = t.rpartition(".")[0]
                if t and t != mod and t not in OUTSIDE:
                    resolved.add(t)
            edges[mod] |= resolved
            if top:
                top_targets |= resolved
            else:
                inner.append(resolved)
        for r in inner:
            if r:
                function_level += 1
                already += bool(r <= top_targets)
    return edges, function_level, already


def undeferred(path: Path) -> tuple[int, list[int]]:
    """The number of function-level imports in ``path``, and the lines of those without
    a ``# deferred:`` comment (on their own lines, or just above their run of imports)."""
    text = path.read_text(encoding="utf-8")
    lines = text.splitlines()
    tree = ast.parse(text)
    place: dict[int, tuple[list, int]] = {}
    for node in ast.walk(tree):
        for name in ("body", "orelse", "finalbody"):
            seq = getattr(node, name, None)
            if isinstance(seq, list):
                for k, child in enumerate(seq):
                    place[id(child)] = (seq, k)

    def marked_above(first: int) -> bool:  # the comment lines just above line `first`
        i = first - 2
        while i >= 0 and lines[i].lstrip().startswith("#"):
            if lines[i].lstrip().startswith(MARK):
                return True
            i -= 1
        return False

    count, missing = 0, []
    for node, top in _imports(tree):
        if top:
            continue
        count += 1
        if any(MARK in line for line in lines[node.lineno - 1:node.end_lineno]):
            continue
        seq, k = place[id(node)]
        while k and isinstance(seq[k - 1], (ast.Import, ast.ImportFrom)):
            k -= 1  # back to the first import of the run
        if not marked_above(seq[k].lineno):
            missing.append(node.lineno)
    return count, missing


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]
    sys.setrecursionlimit(10000)

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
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

    for v in edges:
        if v not in index:
            visit(v)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--verbose", action="store_true", help="print every edge of each cycle")
    args = p.parse_args(argv)
    files = {module_name(f): f for f in sorted(PACKAGE.rglob("*.py"))}
    modules = set(files)
    edges, function_level, already = graph(modules, {m: f for m, f in files.items()
                                                      if m not in OUTSIDE})
    for m in OUTSIDE:
        edges.pop(m, None)
    found = cycles(edges)
    print(f"{len(edges)} modules, {sum(len(e) for e in edges.values())} imports between "
          f"them; {function_level} function-level imports of gyroctl modules, {already} of "
          f"them of a module the file already imports at the top")
    for comp in found:
        print(f"cycle of {len(comp)}: {', '.join(comp)}")
        if args.verbose:
            members = set(comp)
            for m in comp:
                inside = sorted(edges[m] & members)
                print(f"    {m} -> {', '.join(inside)}")
    if not found:
        print("no cycle")
    total = commented = 0
    errors = 0
    for path in files.values():
        rel = path.relative_to(ROOT).as_posix()
        count, missing = undeferred(path)
        total += count
        commented += count - len(missing)
        for line in missing:
            kind = "warning" if rel in BEING_EDITED else "error"
            print(f"{kind}: {rel}:{line}: function-level import without a "
                  f"'{MARK}' comment naming the heavy dependency it defers")
            errors += kind == "error"
    where = f" outside {', '.join(sorted(BEING_EDITED))}" if BEING_EDITED else ""
    print(f"{total} function-level imports in all, {commented} with a '{MARK}' comment; "
          f"{errors} without one{where}")
    return 1 if found or errors else 0


if __name__ == "__main__":
    raise SystemExit(main())
