# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Measures of the source files used by the package gates: function length and branches, the license header.

``branches`` counts the decision points of a function (McCabe's cyclomatic complexity minus one):
``if``/``elif``, conditional expressions, loops, ``except`` clauses, ``case`` clauses, extra
operands of ``and``/``or``, and ``if`` clauses of comprehensions. Nested functions and classes are
measured on their own.
"""
import ast
import os
import re

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
PACKAGES = ("ccdmp_ros", "msg_adapters")
MAX_LINES = 60
MAX_BRANCHES = 12


def python_files(root=ROOT, packages=PACKAGES):
    for pkg in packages:
        for dirpath, _dirs, names in os.walk(os.path.join(root, pkg)):
            for name in sorted(names):
                if name.endswith(".py"):
                    yield os.path.join(dirpath, name)


class _Branches(ast.NodeVisitor):

    def __init__(self):
        self.count = 0

    def generic_visit(self, node):
        if isinstance(node, (ast.If, ast.IfExp, ast.For, ast.AsyncFor, ast.While, ast.ExceptHandler)):
            self.count += 1
        elif isinstance(node, ast.BoolOp):
            self.count += len(node.values) - 1
        elif isinstance(node, ast.comprehension):
            self.count += 1 + len(node.ifs)
        elif isinstance(node, getattr(ast, "match_case", ())):
            self.count += 1
        super().generic_visit(node)

    def visit_FunctionDef(self, node):  # nested: measured separately
        pass

    visit_AsyncFunctionDef = visit_FunctionDef
    visit_ClassDef = visit_FunctionDef
    visit_Lambda = generic_visit


def _body_lines(node):
    body = node.body
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]  # the docstring does not count
    if not body:
        return 0
    return body[-1].end_lineno - body[0].lineno + 1


def functions(path):
    """``(qualified name, first line, body lines, branches)`` of every function in ``path``."""
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    out = []

    def walk(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                b = _Branches()
                for stmt in child.body:
                    b.visit(stmt)
                name = prefix + child.name
                out.append((name, child.lineno, _body_lines(child), b.count))
                walk(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                walk(child, prefix + child.name + ".")

    walk(tree, "")
    return out


def oversized(max_lines=MAX_LINES, max_branches=MAX_BRANCHES):
    """Every function over the limits: ``"path:line name: N lines, M branches"``."""
    bad = []
    for path in python_files():
        for name, line, lines, branches in functions(path):
            if lines > max_lines or branches > max_branches:
                bad.append(f"{os.path.relpath(path, ROOT)}:{line} {name}: {lines} lines, {branches} branches")
    return bad


if __name__ == "__main__":
    for row in oversized():
        print(row)


#: The first line of every source file, and the license header that follows it (test_copyright.py).
COPYRIGHT = re.compile(r"# Copyright \d{4}(-\d{4})? ccdmp_ros maintainers\n")
LICENSE_HEADER = """#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.
"""


def header_problem(text):
    """Return what is wrong with the start of a source file's text, or None."""
    first = COPYRIGHT.match(text)
    if first is None:
        return "does not start with '# Copyright <year> ccdmp_ros maintainers'"
    if not text[first.end():].startswith(LICENSE_HEADER):
        return "the Apache-2.0 license header does not follow the copyright line"
    return None
