"""The package's layering: no import cycle anywhere (imports inside functions
counted), every module imports only its own layer and those below, imports
stand at the top of files, and the math layers work without Mitsuba and Dr.Jit.

Layers, from the bottom: the base modules (``raycga/__init__``, ``_llvm``, ``resources``, ``progress``,
``errors``, ``atomic``), ``cga``, ``geometry``, ``cameras``, ``rendering``,
``validation``, ``animation``, ``calibration``, ``datasets``, ``apps``.
"""
from __future__ import annotations

import ast
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "raycga"
LAYERS = ["cga", "geometry", "cameras", "rendering", "validation", "animation", "calibration",
          "datasets", "apps"]
BASE = {"raycga", "raycga._llvm", "raycga.errors", "raycga.atomic", "raycga.resources",
        "raycga.progress"}
#: ``python -m raycga`` is the command line: the top layer
ENTRY = {"raycga.__main__": "apps"}
#: third-party modules that may be imported inside a function: optional accelerators
OPTIONAL = {"drjit", "drjit.llvm"}
#: the layers that must not need Mitsuba or Dr.Jit, and a module of each to exercise
MATH_MODULES = ["raycga.cga", "raycga.geometry", "raycga.cameras", "raycga.validation",
                "raycga.validation.reference", "raycga.validation.study",
                "raycga.animation.motion", "raycga.animation.deform"]


def _modules():
    out = {}
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


MODULES = _modules()


def _resolve(mod: str, node: ast.ImportFrom) -> list[str]:
    """The raycga modules an ImportFrom names (a submodule where it is one)."""
    is_pkg = MODULES[mod].name == "__init__.py"
    if node.level:
        base = mod.split(".") if is_pkg else mod.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        target = ".".join(base + ([node.module] if node.module else []))
    else:
        target = node.module or ""
    if not target.startswith("raycga"):
        return []
    out = []
    for alias in node.names:
        sub = f"{target}.{alias.name}"
        out.append(sub if sub in MODULES else target)
    return out


def _imports(mod: str):
    """(raycga modules imported, [(lineno, name) of imports inside functions])."""
    tree = ast.parse(MODULES[mod].read_text(), filename=str(MODULES[mod]))
    deps, nested = set(), []
    func_nodes = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for sub in ast.walk(node):
                if isinstance(sub, (ast.Import, ast.ImportFrom)):
                    func_nodes.add(id(sub))
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
            deps |= {n for n in names if n.startswith("raycga")}
        elif isinstance(node, ast.ImportFrom):
            found = _resolve(mod, node)
            deps |= set(found)
            names = found or [node.module or ""]
        if id(node) in func_nodes:
            nested += [(node.lineno, n) for n in names]
    deps.discard(mod)
    return deps, nested


GRAPH = {m: _imports(m)[0] for m in MODULES}


def _layer(mod: str) -> int:
    if mod in BASE:
        return -1
    return LAYERS.index(ENTRY.get(mod) or mod.split(".")[1])


def test_every_module_is_in_a_layer():
    for m in MODULES:
        assert m in BASE or m in ENTRY or m.split(".")[1] in LAYERS, f"{m} is in no layer"


def test_no_import_cycle():
    """Tarjan's strongly connected components of the import graph are all single."""
    index, low, stack, on, sccs = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in GRAPH[v]:
            if w not in MODULES:
                continue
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
            sccs.append(comp)

    sys.setrecursionlimit(10000)
    for v in MODULES:
        if v not in index:
            visit(v)
    cycles = [sorted(c) for c in sccs if len(c) > 1]
    assert not cycles, f"import cycles: {cycles}"


def test_imports_go_down_the_layers():
    bad = [(m, d) for m, deps in GRAPH.items() for d in deps
           if d in MODULES and _layer(d) > _layer(m)]
    assert not bad, "modules importing a layer above their own: " + ", ".join(
        f"{m} -> {d}" for m, d in bad)


def test_imports_at_the_top_of_files():
    """Inside functions only optional accelerators are imported (never raycga itself)."""
    bad = [(m, ln, n) for m in MODULES for ln, n in _imports(m)[1] if n not in OPTIONAL]
    assert not bad, "imports inside functions: " + ", ".join(f"{m}:{ln} {n}" for m, ln, n in bad)


def test_the_graph_sees_imports():
    """The parser finds relative and absolute imports (a check of this test itself)."""
    assert "raycga.cameras.unified" in GRAPH["raycga.cameras.central"]
    assert "raycga.geometry.mirror" in GRAPH["raycga.cameras.unified"]
    assert "raycga.rendering.render" in GRAPH["raycga.apps.cli"]
    assert "raycga" in GRAPH["raycga.rendering.render"]          # llvm_status


def test_math_layers_need_neither_mitsuba_nor_drjit():
    """With mitsuba and drjit made unimportable, the math layers import and work."""
    code = textwrap.dedent(f"""
        import sys
        class Block:
            def find_spec(self, name, path=None, target=None):
                if name.split('.')[0] in ('mitsuba', 'drjit'):
                    raise ImportError('blocked: ' + name)
        sys.meta_path.insert(0, Block())
        import importlib
        for m in {MATH_MODULES!r}:
            importlib.import_module(m)
        import numpy as np
        from raycga.cameras import UnifiedCamera
        from raycga.validation import validate_line_images
        from raycga.validation.reference import render_reference
        cam = UnifiedCamera.para(1.0, 4.0, (96, 96), 40.0, 175.0)
        lines = [([-4.0, 1.0, -0.3], [4.0, 1.0, -0.3], 0.06)]
        res = validate_line_images(render_reference(cam, [l + (1.0,) for l in lines], spp=3),
                                   cam, lines, min_points=4)
        assert res[0].status in ('pass', 'fail', 'skipped'), res[0]
        from raycga.animation.deform import RotorDeformer, cube_mesh, trilinear_weights
        V, F = cube_mesh(4)
        RotorDeformer(V, trilinear_weights(V), backend='numpy')
        bad = [k for k in sys.modules if k.split('.')[0] in ('mitsuba', 'drjit')]
        assert not bad, bad
        print('ok')
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=PKG.parent, timeout=300)
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stderr


@pytest.mark.parametrize("mod", MATH_MODULES[:3])
def test_import_raycga_math_does_not_import_mitsuba(mod):
    """Plain ``import raycga.cga`` (mitsuba installed) leaves Mitsuba unloaded; the
    plugins are registered when Mitsuba is imported afterwards."""
    code = (f"import sys, {mod}; assert 'mitsuba' not in sys.modules and 'drjit' not in "
            "sys.modules, sorted(k for k in sys.modules if k.startswith(('mitsuba', 'drjit')))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       cwd=PKG.parent, timeout=120)
    assert r.returncode == 0, r.stderr
