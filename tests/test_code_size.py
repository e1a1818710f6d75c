"""No function of the package over 60 code lines (issue #17), the numba kernels aside.

A function's code lines are the lines of its body, the signature, the docstring, blank
lines and comment-only lines not counted; a nested function counts in its parent too.
compiled.py is exempt: its kernels are written as flat loops for numba.
"""
import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "seiko_drake"
MAX_CODE_LINES = 60
EXEMPT = {"compiled.py"}


def _docstring_lines(node: ast.AST) -> set[int]:
    body = node.body  # type: ignore[attr-defined]
    first = body[0]
    if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
            and isinstance(first.value.value, str)):
        return set(range(first.lineno, first.end_lineno + 1))
    return set()


def code_lines(source_lines: list[str], node: ast.AST) -> int:
    """Body lines of a function that hold code (not the docstring, blank or comment-only)."""
    skip = _docstring_lines(node)
    count = 0
    for ln in range(node.body[0].lineno, node.end_lineno + 1):  # type: ignore[attr-defined]
        text = source_lines[ln - 1].strip()
        if ln not in skip and text and not text.startswith("#"):
            count += 1
    return count


def function_sizes(path: Path) -> list[tuple[int, str]]:
    """(code lines, qualified name) of every function and method in a file."""
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines()
    out = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = prefix + child.name
                out.append((code_lines(lines, child), name))
                visit(child, name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")
            else:
                visit(child, prefix)

    visit(ast.parse(source, filename=str(path)), "")
    return out


def test_code_lines_counter():
    source = '''
def f(a,
      b):
    """Doc.

    More doc.
    """
    # a comment
    x = a

    y = (b +  # trailing comment
         1)
    return x + y
'''
    path_lines = source.splitlines()
    (fn,) = [n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.FunctionDef)]
    assert code_lines(path_lines, fn) == 4


def test_no_function_over_60_code_lines():
    files = sorted(p for p in PACKAGE.rglob("*.py") if p.name not in EXEMPT)
    assert len(files) > 20
    offenders = [(n, f"{p.relative_to(PACKAGE.parent)}:{name}")
                 for p in files for n, name in function_sizes(p) if n > MAX_CODE_LINES]
    for n, where in sorted(offenders, reverse=True):
        print(f"{where}: {n} code lines (max {MAX_CODE_LINES})")
    assert not offenders, f"functions over {MAX_CODE_LINES} code lines: {sorted(offenders)}"
