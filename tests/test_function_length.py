"""No function over about 120 lines outside generated code (issue 23).

Read with :mod:`ast` over ``workbench/`` and ``analysis/``: a function's length is its body
from the first statement after the docstring to the last line of its last statement (comments
and blank lines inside count, the signature and the docstring do not). Nested functions count
in their enclosing function and on their own.
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("workbench", "analysis")
MAX_BODY_LINES = 120

#: Generated modules (written by workbench.codegen, not edited by hand).
GENERATED = {"workbench/_generated.py"}

#: Functions still over the limit: "path:name" -> why. Empty: the two study builds that were
#: (analysis/validation.py and analysis/model.py) are split into named steps. An entry added
#: here must name a function that is still long (the test below).
ALLOWED: dict[str, str] = {}


def body_lines(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of `fn`'s body, without its docstring."""
    body = fn.body
    if (body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
            and isinstance(body[0].value.value, str)):
        body = body[1:]
    if not body:
        return 0
    return body[-1].end_lineno - body[0].lineno + 1


def functions(root: Path = ROOT):
    """(``path:name``, line, body lines) of every function under FOLDERS, generated files
    left out."""
    out = []
    for folder in FOLDERS:
        for path in sorted((root / folder).rglob("*.py")):
            rel = path.relative_to(root).as_posix()
            if rel in GENERATED:
                continue
            for node in ast.walk(ast.parse(path.read_text(), filename=rel)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    out.append((f"{rel}:{node.name}", node.lineno, body_lines(node)))
    return out


def test_no_function_is_over_the_limit():
    long = [f"{name} (line {line}): {n} lines" for name, line, n in functions()
            if n > MAX_BODY_LINES and name not in ALLOWED]
    assert long == [], (f"functions over {MAX_BODY_LINES} body lines (split them into named "
                        f"steps):\n  " + "\n  ".join(long))


def test_the_allowed_long_functions_are_still_long():
    """ALLOWED does not go stale: each entry, if any, names a function that still exists and
    is still over the limit."""
    lengths = {name: n for name, _, n in functions()}
    missing = [name for name in ALLOWED if name not in lengths]
    stale = [name for name in ALLOWED if name in lengths and lengths[name] <= MAX_BODY_LINES]
    assert missing == [], f"no such function, drop from ALLOWED: {missing}"
    assert stale == [], f"no longer over the limit, drop from ALLOWED: {stale}"


def test_the_split_study_builds_stay_short():
    """The two study builds once allowed over the limit are split into named steps of at most
    about 100 lines."""
    lengths = {name: n for name, _, n in functions()}
    for path in ("analysis/validation.py", "analysis/model.py"):
        mine = {name: n for name, n in lengths.items() if name.startswith(path + ":")}
        assert max(mine.values()) <= 100, mine


def test_body_lines_leaves_out_the_signature_and_the_docstring():
    src = ('def f(a,\n      b):\n    """Doc\n\n    more."""\n    x = 1\n    # note\n\n'
           '    return (x +\n            1)\n')
    (fn,) = ast.parse(src).body
    assert body_lines(fn) == 5
    assert body_lines(ast.parse("def g():\n    'only a docstring'\n").body[0]) == 0
