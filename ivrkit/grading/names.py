"""Grading, reading code: the names a cell binds, the names it reads, the modules it imports.

The grader reads cells without running them: :func:`bound_names` for the instructor's names the
guard keeps and the student's functions it wraps, :func:`imported_modules` for the packages it
protects, and :func:`read_names` for the check that a cell skipped when grading
(:mod:`ivrkit.grading.display`) binds nothing a later cell needs.
"""

import ast

from ivrkit.coursework import python_source

_SCOPES = (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda, ast.ListComp,
           ast.SetComp, ast.DictComp, ast.GeneratorExp)


def _tree(source):
    try:
        return ast.parse(python_source(source))
    except SyntaxError:
        return None


class _Binder(ast.NodeVisitor):
    """Collects the names a module-level block binds; function and class bodies are theirs."""

    def __init__(self):
        self.names = set()

    def visit_Name(self, node):
        if isinstance(node.ctx, (ast.Store, ast.Del)):
            self.names.add(node.id)

    def visit_FunctionDef(self, node):
        self.names.add(node.name)

    visit_AsyncFunctionDef = visit_ClassDef = visit_FunctionDef

    def visit_alias(self, node):
        self.names.add((node.asname or node.name).partition(".")[0])

    def visit_Lambda(self, node):
        pass  # a lambda's and a comprehension's variables are local to them

    visit_ListComp = visit_SetComp = visit_DictComp = visit_GeneratorExp = visit_Lambda


def bound_names(source):
    """Return the names a cell binds at top level (assignments, defs, imports, loops, ...).

    >>> sorted(bound_names("import numpy as np\\ndef f(): y = 1\\nfor i in range(2): x, z = 1, 2"))
    ['f', 'i', 'np', 'x', 'z']
    """
    tree = _tree(source)
    binder = _Binder()
    if tree is not None:
        binder.visit(tree)
    return binder.names


def imported_modules(source):
    """Return the modules a cell imports or reaches as attributes of an imported package.

    >>> sorted(imported_modules("import numpy as np\\nnp.testing.assert_allclose(1, 1)"))
    ['numpy', 'numpy.testing', 'numpy.testing.assert_allclose']
    """
    tree = _tree(source)
    if tree is None:
        return set()
    modules, aliases = set(), {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                modules.add(alias.name)
                aliases[alias.asname or alias.name.partition(".")[0]] = (
                    alias.name if alias.asname else alias.name.partition(".")[0])
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            modules.add(node.module)
            modules.update(f"{node.module}.{alias.name}" for alias in node.names)
    for node in ast.walk(tree):
        chain = []
        while isinstance(node, ast.Attribute):
            chain.insert(0, node.attr)
            node = node.value
        if isinstance(node, ast.Name) and node.id in aliases and chain:
            for end in range(1, len(chain) + 1):
                modules.add(".".join([aliases[node.id], *chain[:end]]))
    return modules


# --- what a cell reads from the cells before it -------------------------------------------------

def _scan(node, local, loads, declared):
    """Names bound in and read by one scope's body; nested scopes count by their free names."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, _SCOPES):
            loads |= _free(child)
            if hasattr(child, "name"):
                local.add(child.name)
            continue
        if isinstance(child, ast.Name):
            (loads if isinstance(child.ctx, ast.Load) else local).add(child.id)
        elif isinstance(child, ast.alias):
            local.add((child.asname or child.name).partition(".")[0])
        elif isinstance(child, ast.ExceptHandler) and child.name:
            local.add(child.name)
        elif isinstance(child, (ast.Global, ast.Nonlocal)):
            declared.update(child.names)
        elif isinstance(child, (ast.MatchAs, ast.MatchStar)) and child.name:
            local.add(child.name)
        _scan(child, local, loads, declared)


def _free(node):
    """Return the names a function, class, lambda or comprehension reads from around it."""
    local, loads, declared = set(), set(), set()
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
        arguments = node.args
        for arg in (*arguments.posonlyargs, *arguments.args, *arguments.kwonlyargs,
                    arguments.vararg, arguments.kwarg):
            if arg is not None:
                local.add(arg.arg)
        # Defaults and decorators are read where the function is defined: count them too.
        for expression in (*arguments.defaults, *arguments.kw_defaults,
                           *getattr(node, "decorator_list", ())):
            if expression is not None:
                _scan(ast.Expression(expression), set(), loads, set())
        body = node.body if isinstance(node.body, list) else [ast.Expr(node.body)]
        for statement in body:
            _scan(ast.Module([statement], []), local, loads, declared)
    else:
        _scan(node, local, loads, declared)
    return (loads - local) | (loads & declared)


class _Reader:
    """Walks a cell's statements in source order: names read before the cell binds them."""

    def __init__(self):
        self.bound, self.reads = set(), set()

    def read(self, name):
        if name not in self.bound:
            self.reads.add(name)

    def block(self, statements):
        for statement in statements:
            self.statement(statement)

    def statement(self, node):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            for name in _free(node):
                self.read(name)
            self.bound.add(node.name)
        elif isinstance(node, ast.Assign):
            self.expression(node.value)
            for target in node.targets:
                self.target(target)
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            if node.value is not None:
                self.expression(node.value)
            if isinstance(node, ast.AugAssign) and isinstance(node.target, ast.Name):
                self.read(node.target.id)
            self.target(node.target)
        elif isinstance(node, (ast.For, ast.AsyncFor)):
            self.expression(node.iter)
            self.target(node.target)
            self.block(node.body)
            self.block(node.orelse)
        elif isinstance(node, (ast.With, ast.AsyncWith)):
            for item in node.items:
                self.expression(item.context_expr)
                if item.optional_vars is not None:
                    self.target(item.optional_vars)
            self.block(node.body)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            self.bound.update((a.asname or a.name).partition(".")[0] for a in node.names)
        elif isinstance(node, (ast.If, ast.While)):
            self.expression(node.test)
            self.block(node.body)
            self.block(node.orelse)
        elif isinstance(node, (ast.Try, getattr(ast, "TryStar", ast.Try))):
            self.block(node.body)
            for handler in node.handlers:
                if handler.type is not None:
                    self.expression(handler.type)
                if handler.name:
                    self.bound.add(handler.name)
                self.block(handler.body)
            self.block(node.orelse)
            self.block(node.finalbody)
        else:  # expressions, return, del, assert, raise, match, ...: read in order
            self.expression(node)

    def expression(self, node):
        local, loads = set(), set()
        _scan(ast.Module([node if isinstance(node, ast.stmt) else ast.Expr(node)], []), local,
              loads, set())
        for name in sorted(loads):
            self.read(name)
        self.bound |= local

    def target(self, node):
        if isinstance(node, ast.Name):
            self.bound.add(node.id)
        elif isinstance(node, (ast.Tuple, ast.List)):
            for element in node.elts:
                self.target(element)
        elif isinstance(node, ast.Starred):
            self.target(node.value)
        else:  # obj.attr = ..., obj[i] = ...: reads obj (and i)
            self.expression(node)


def read_names(source):
    """Return the names a cell reads that it has not bound itself first: what it needs from
    the cells before it.

    Statements count in source order; a function's body counts where the function is defined
    (with the names it reads from outside), so a name a function defined here needs counts
    even if the call comes in a later cell. A cell that does not parse reads nothing known.

    >>> sorted(read_names("x = f(y)\\nprint(x)\\nwith Sim() as sim:\\n    sim.step(z)"))
    ['Sim', 'f', 'print', 'y', 'z']
    >>> sorted(read_names("def g(a):\\n    return a + b\\n[t for t in items]"))
    ['b', 'items']
    """
    tree = _tree(source)
    reader = _Reader()
    if tree is not None:
        reader.block(tree.body)
    return reader.reads
