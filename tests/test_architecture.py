"""The kit's shape, as rules: one-way layers, no cycles, private names stay home, a stdlib kernel.

The layers are an import-linter contract in ``pyproject.toml`` (``lint-imports`` checks it); the
other rules are read here from the source with :mod:`ast`, so a lazy import inside a function
counts as much as one at the top of a module.
"""

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "ivrkit"


def module_name(path):
    """``ivrkit/vision/angles.py`` -> ``ivrkit.vision.angles`` (``__init__`` -> the package)."""
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {module_name(path): path for path in sorted(PACKAGE.rglob("*.py"))}


def home(module):
    """The unit a private name may not leave: a subpackage, or a top-level module itself."""
    parts = module.split(".")
    if len(parts) >= 2 and (PACKAGE / parts[1]).is_dir():
        return ".".join(parts[:2])
    return module


def imports(path):
    """``[(line, imported module, [names])]`` of every import in a file, relative ones resolved."""
    module = module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, []) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            found.append((node.lineno, base, [alias.name for alias in node.names]))
    return found


def is_private(name):
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def kit_imports(path):
    """Modules of the kit that ``path`` imports.

    ``from package import module`` counts as importing that module (as import-linter counts it),
    ``from package import name`` as importing the package's ``__init__``.
    """
    out = set()
    for _, base, names in imports(path):
        if base != "ivrkit" and not base.startswith("ivrkit."):
            continue
        submodules = {f"{base}.{name}" for name in names if f"{base}.{name}" in MODULES}
        out.update(submodules)
        if not names or len(submodules) < len(names):  # a name of the package itself
            out.add(base)
    return out - {module_name(path)}


def test_the_layers_contract_holds():
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent)) or shutil.which(
        "lint-imports")
    if lint is None:
        if os.environ.get("CI") == "true":
            pytest.fail("lint-imports is missing on CI: pip install -r requirements-dev.txt")
        pytest.skip("import-linter is not installed (pip install -r requirements-dev.txt)")
    result = subprocess.run([lint], cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "0 broken" in result.stdout, result.stdout[-3000:]


def test_no_import_cycles():
    graph = {module: {m for m in kit_imports(path) if m in MODULES}
             for module, path in MODULES.items()}
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(node):  # Tarjan's strongly connected components
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in graph[node]:
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1 or node in graph[node]:
                cycles.append(sorted(component))

    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(graph)))
    for node in graph:
        if node not in index:
            visit(node)
    assert cycles == [], f"import cycles: {cycles}"


def test_private_names_never_leave_their_subpackage():
    crossings = []
    for module, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        aliases = {}
        for line, base, names in imports(path):
            if base != "ivrkit" and not base.startswith("ivrkit."):
                continue
            if any(is_private(part) for part in base.split(".")) and home(base) != home(module):
                crossings.append(f"{module}:{line} imports {base}")
            for name in names:
                target = f"{base}.{name}"
                if is_private(name) and home(base) != home(module):
                    crossings.append(f"{module}:{line} imports {base}.{name}")
                if target in MODULES:
                    aliases[name] = target
        for node in ast.walk(tree):  # kinematics._fk through an imported module
            if (isinstance(node, ast.Attribute) and is_private(node.attr)
                    and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and home(aliases[node.value.id]) != home(module)):
                crossings.append(f"{module}:{node.lineno} uses "
                                 f"{aliases[node.value.id]}.{node.attr}")
    assert crossings == [], "private names crossing a subpackage boundary:\n" + "\n".join(
        crossings)


def test_the_grading_kernel_imports_only_the_standard_library():
    kernel = PACKAGE / "grading" / "kernel"
    outside = []
    for path in sorted(kernel.glob("*.py")):
        if path.name == "__init__.py":
            continue  # the grader's side: it reads the kernel's texts, and is not sent in
        for line, base, _ in imports(path):
            top = base.split(".")[0]
            if base.startswith("ivrkit.grading.kernel"):
                continue  # each other, for their doctests only (the kernel runs their texts)
            if top not in sys.stdlib_module_names:
                outside.append(f"{path.name}:{line} imports {base}")
    assert outside == [], "the kernel files may use only the standard library:\n" + "\n".join(
        outside)


def test_no_family_of_prefixed_modules():
    names = sorted({path.stem for path in PACKAGE.glob("*.py")} - {"__init__", "__main__"}
                   | {path.name for path in PACKAGE.iterdir()
                      if path.is_dir() and (path / "__init__.py").exists()})
    families = [(a, b) for a in names for b in names if a != b and b.startswith(a + "_")]
    prefixes = {}
    for name in names:
        if "_" in name:
            prefixes.setdefault(name.split("_")[0], []).append(name)
    families += [tuple(group) for group in prefixes.values() if len(group) > 1]
    assert families == [], f"prefixed modules that should be a subpackage: {families}"


@pytest.mark.parametrize("package", sorted(
    path.name for path in PACKAGE.iterdir() if (path / "__init__.py").exists() and path.name != "data"))
def test_each_subpackage_lists_its_public_names(package):
    import importlib

    module = importlib.import_module(f"ivrkit.{package}")
    listed = getattr(module, "__all__", None)
    assert listed, f"ivrkit.{package} has no __all__ listing its public names"
    missing = [name for name in listed if not hasattr(module, name)]
    assert missing == [], f"ivrkit.{package}.__all__ names what it does not have: {missing}"
