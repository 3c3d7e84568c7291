"""Which public definitions have numpydoc sections: the docstring style's coverage.

    python tools/docstring_coverage.py [MODULE_FILE ...] [--missing]

For every public function, method and class (a name without a leading underscore, at module
level or in a public class) of the given files (default: every module of the installed
folders, ``common/ hydro/ control/ runs/``), this counts the docstrings that have a numpydoc
``Parameters`` section (when the definition takes parameters) and a ``Returns`` or
``Yields`` section (when a function returns something: an annotation other than ``None``),
and prints the totals per file; ``--missing`` lists the definitions that lack one. Static
(``ast``): nothing is imported. The documented API's modules are listed in ``docs/api/*.md``.
"""

from __future__ import annotations

import ast
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("common", "hydro", "control", "runs")


@dataclass(frozen=True)
class Definition:
    """One public definition and what its docstring lacks."""

    file: str
    name: str
    line: int
    missing: tuple[str, ...]


def _sections(doc: str) -> set[str]:
    lines = doc.splitlines()
    return {
        lines[i].strip()
        for i in range(len(lines) - 1)
        if lines[i + 1].strip() and set(lines[i + 1].strip()) == {"-"}
    }


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    a = node.args
    names = [p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [p.arg for p in (a.vararg, a.kwarg) if p is not None]
    if method and names and names[0] in ("self", "cls"):
        names = names[1:]
    return names


def _returns(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    r = node.returns
    return r is not None and not (isinstance(r, ast.Constant) and r.value is None)


def _check(
    doc: str | None, params: list[str], returns: bool, fields: bool = False
) -> tuple[str, ...]:
    """What a docstring lacks; a class of fields (a dataclass) may say them as Attributes."""
    if not doc:
        return ("docstring",)
    sections = _sections(doc)
    missing = []
    accepted = {"Parameters", "Attributes"} if fields else {"Parameters"}
    if params and not sections & accepted:
        missing.append("Parameters")
    if returns and not sections & {"Returns", "Yields"}:
        missing.append("Returns")
    return tuple(missing)


def definitions(path: Path) -> list[Definition]:
    """Every public definition of one module and what its docstring lacks.

    Parameters
    ----------
    path : Path
        A Python source file.

    Returns
    -------
    list[Definition]
        In source order; ``missing`` is empty for a complete docstring.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"))
    name = path.relative_to(REPO).as_posix() if path.is_relative_to(REPO) else str(path)
    out: list[Definition] = []

    def visit(body: list[ast.stmt], prefix: str, in_class: bool) -> None:
        for node in body:
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                public = not node.name.startswith("_") or node.name == "__init__"
                if not public or node.name == "__init__":
                    continue  # __init__'s parameters are the class's
                decorators = {getattr(d, "id", getattr(d, "attr", "")) for d in node.decorator_list}
                if "property" in decorators:
                    params, returns = [], False  # a property documents what it holds
                else:
                    params, returns = _parameters(node, in_class), _returns(node)
                missing = _check(ast.get_docstring(node), params, returns)
                out.append(Definition(name, prefix + node.name, node.lineno, missing))
            elif isinstance(node, ast.ClassDef) and not node.name.startswith("_"):
                init = next(
                    (
                        n
                        for n in node.body
                        if isinstance(n, ast.FunctionDef) and n.name == "__init__"
                    ),
                    None,
                )
                fields = [
                    n
                    for n in node.body
                    if isinstance(n, ast.AnnAssign) and isinstance(n.target, ast.Name)
                ]
                params = (
                    _parameters(init, True) if init is not None else [f.target.id for f in fields]
                )
                missing = _check(ast.get_docstring(node), params, False, init is None)
                out.append(Definition(name, prefix + node.name, node.lineno, missing))
                visit(node.body, prefix + node.name + ".", True)

    visit(tree.body, "", False)
    return out


def main(argv: list[str]) -> int:
    """Print the coverage per file (and ``--missing``: what lacks); the exit status."""
    show_missing = "--missing" in argv
    files = [Path(a).resolve() for a in argv if a != "--missing"]
    if not files:
        files = sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))
    total = complete = 0
    for path in files:
        found = definitions(path)
        done = sum(not d.missing for d in found)
        total += len(found)
        complete += done
        if found:
            print(f"{done:4d} / {len(found):4d}  {found[0].file}")
        if show_missing:
            for d in found:
                if d.missing:
                    print(f"      {d.file}:{d.line} {d.name}: no {', '.join(d.missing)}")
    print(f"{complete} of {total} public definitions have the numpydoc sections they need")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
