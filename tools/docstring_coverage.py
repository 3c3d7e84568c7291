"""Which public definitions have numpydoc sections: the docstring style's coverage.

    python tools/docstring_coverage.py [MODULE_FILE ...] [--api] [--missing]

For every public function, method and class (a name without a leading underscore, at module
level or in a public class) of the given files (default: every module of the installed
folders, ``common/ hydro/ control/ runs/ envs/``), this counts the docstrings that have the
numpydoc sections the definition needs, and prints the totals per file; ``--missing`` lists
the definitions that lack one. Static (``ast``): nothing is imported.

What a definition needs:

- a ``Parameters`` section that names every parameter (``self``/``cls`` aside; ``*args`` and
  ``**kwargs`` by their names) when it takes any; a class names its constructor's parameters
  (``__init__``'s), or, without an ``__init__`` (a dataclass, a named tuple, a protocol), its
  annotated fields under ``Parameters`` or ``Attributes``;
- a ``Returns`` or ``Yields`` section when a function returns something: a return annotation
  other than ``None``, ``NoReturn`` and ``Never``, or, without an annotation, a ``return`` of
  a value or a ``yield`` in its body. A function that takes nothing needs no ``Parameters``;
  one that returns ``None`` (``-> None`` says so) or never returns (``-> NoReturn``) needs no
  ``Returns``;
- nothing for a property: it is rendered as the attribute it holds, with its docstring.

``--api`` restricts the count to the documented API: what the MkDocs API reference renders
(``docs/api/*.md``, mkdocstrings' ``::: module`` blocks and their ``members`` lists; the
modules' files found through ``pyproject.toml``'s ``package-dir``). A block without a
``members`` list renders every public definition written in the module (not the names it
imports); with one, the listed members. Either way a rendered class brings its public methods
and nested classes. A public member without a docstring is counted (as lacking one), although
mkdocstrings hides it (``show_if_no_docstring`` is off): the page then misses it.
"""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("common", "hydro", "control", "runs", "envs")
API_PAGES = REPO / "docs" / "api"
_BLOCK = re.compile(r"^::: *([\w.]+) *$")
_ENTRY = re.compile(r"^(\*{0,2}\w+(?: *, *\*{0,2}\w+)*)(?: *:.*)?$")


@dataclass(frozen=True)
class Definition:
    """One public definition and what its docstring lacks.

    Parameters
    ----------
    file : str
        The module's file, relative to the repository (POSIX separators).
    name : str
        The definition's name in its module, dotted for a class's member (``Class.method``).
    line : int
        The line of its ``def`` or ``class`` statement (1-based).
    missing : tuple[str, ...]
        What its docstring lacks: ``"docstring"``, ``"Parameters"``, ``"Parameters (a, b)"``
        (the section does not name ``a`` and ``b``) or ``"Returns"``; empty when complete.
    """

    file: str
    name: str
    line: int
    missing: tuple[str, ...]


def _sections(doc: str) -> dict[str, list[str]]:
    """The docstring's numpydoc sections: each title and the lines under it."""
    lines = doc.splitlines()
    starts = [
        i
        for i in range(len(lines) - 1)
        if lines[i + 1].strip() and set(lines[i + 1].strip()) == {"-"} and lines[i].strip()
    ]
    return {
        lines[i].strip(): lines[i + 2 : (starts[k + 1] if k + 1 < len(starts) else len(lines))]
        for k, i in enumerate(starts)
    }


def _named(lines: list[str]) -> set[str]:
    """The names a Parameters or Attributes section lists (``a, b : float`` names two)."""
    body = [line for line in lines if line.strip()]
    if not body:
        return set()
    indent = min(len(line) - len(line.lstrip()) for line in body)
    names: set[str] = set()
    for line in body:
        if len(line) - len(line.lstrip()) == indent and (m := _ENTRY.match(line.strip())):
            names.update(n.strip().lstrip("*") for n in m.group(1).split(","))
    return names


def _parameters(node: ast.FunctionDef | ast.AsyncFunctionDef, method: bool) -> list[str]:
    a = node.args
    names = [p.arg for p in (*a.posonlyargs, *a.args, *a.kwonlyargs)]
    names += [p.arg for p in (a.vararg, a.kwarg) if p is not None]
    decorators = {getattr(d, "id", getattr(d, "attr", "")) for d in node.decorator_list}
    if method and names and names[0] in ("self", "cls") and "staticmethod" not in decorators:
        names = names[1:]
    return names


def _own_nodes(node: ast.AST):
    """The nodes of a function's body, not those of the functions and classes it defines."""
    for child in ast.iter_child_nodes(node):
        if not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            yield child
            yield from _own_nodes(child)


def _returns(node: ast.FunctionDef | ast.AsyncFunctionDef) -> bool:
    r = node.returns
    if r is not None:
        nothing = isinstance(r, ast.Constant) and r.value in (None, "NoReturn", "Never")
        name = getattr(r, "id", getattr(r, "attr", None))
        return not (nothing or name in ("NoReturn", "Never"))
    return any(
        isinstance(n, (ast.Yield, ast.YieldFrom))
        or (
            isinstance(n, ast.Return)
            and n.value is not None
            and not (isinstance(n.value, ast.Constant) and n.value.value is None)
        )
        for n in _own_nodes(node)
    )


def _check(
    doc: str | None, params: list[str], returns: bool, fields: bool = False
) -> tuple[str, ...]:
    """What a docstring lacks; a class of fields (a dataclass) may say them as Attributes."""
    if not doc:
        return ("docstring",)
    sections = _sections(doc)
    missing = []
    accepted = ("Parameters", "Attributes") if fields else ("Parameters",)
    if params:
        present = [t for t in accepted if t in sections]
        named = set().union(*(_named(sections[t]) for t in present))
        unnamed = [p for p in params if p not in named]
        if not present:
            missing.append("Parameters")
        elif unnamed:
            missing.append(f"Parameters ({', '.join(unnamed)})")
    if returns and not {"Returns", "Yields"} & sections.keys():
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
                if node.name.startswith("_"):
                    continue  # private; __init__'s parameters are the class's
                decorators = {getattr(d, "id", getattr(d, "attr", "")) for d in node.decorator_list}
                if "property" in decorators or "cached_property" in decorators:
                    params, returns = [], False  # a property documents what it holds
                elif decorators & {"setter", "deleter"}:
                    continue  # the property's other half: rendered as the one attribute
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
                    if isinstance(n, ast.AnnAssign)
                    and isinstance(n.target, ast.Name)
                    and not n.target.id.startswith("_")
                ]
                params = (
                    _parameters(init, True) if init is not None else [f.target.id for f in fields]
                )
                missing = _check(ast.get_docstring(node), params, False, init is None)
                out.append(Definition(name, prefix + node.name, node.lineno, missing))
                visit(node.body, prefix + node.name + ".", True)

    visit(tree.body, "", False)
    return out


def module_data(path: Path) -> set[str]:
    """The names a module assigns at its top level (its constants, such as a stage list).

    Parameters
    ----------
    path : Path
        A Python source file.

    Returns
    -------
    set[str]
        The targets of its module-level ``=`` and annotated assignments.
    """
    names: set[str] = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign):
            names |= {t.id for t in node.targets if isinstance(t, ast.Name)}
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names


def module_file(module: str, repo: Path = REPO) -> Path:
    """The source file of an ``odin_sim`` module, through ``pyproject.toml``'s package-dir.

    Parameters
    ----------
    module : str
        A dotted module name, e.g. ``odin_sim.runs.config.scenario``.
    repo : Path
        The checkout, with ``pyproject.toml``.

    Returns
    -------
    Path
        The module's ``.py`` file (a package's ``__init__.py``).

    Raises
    ------
    ValueError
        When no package-dir entry holds ``module``, or its file does not exist.
    """
    mapping = tomllib.loads((repo / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"
    ]["package-dir"]
    holders = [p for p in mapping if module == p or module.startswith(p + ".")]
    if not holders:
        raise ValueError(f"{module}: in no package-dir entry of pyproject.toml")
    package = max(holders, key=len)
    folder = repo / mapping[package]
    rest = module[len(package) :].lstrip(".").split(".") if module != package else []
    candidates = [folder.joinpath(*rest, "__init__.py")]
    if rest:
        candidates.insert(0, folder.joinpath(*rest).with_suffix(".py"))
    for path in candidates:
        if path.is_file():
            return path
    raise ValueError(f"{module}: no source file under {folder}")


def api_blocks(pages: Path = API_PAGES) -> list[tuple[str, tuple[str, ...] | None]]:
    """The ``::: module`` blocks of the API pages and their ``members`` lists.

    Parameters
    ----------
    pages : Path
        The folder of the API reference's Markdown pages (``docs/api``).

    Returns
    -------
    list[tuple[str, tuple[str, ...] | None]]
        ``(module, members)`` in page order; ``members`` is ``None`` for a block that renders
        every public member.
    """
    blocks: list[tuple[str, tuple[str, ...] | None]] = []
    for page in sorted(pages.glob("*.md")):
        lines = page.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines):
            if not (m := _BLOCK.match(line)):
                continue
            members: list[str] | None = None
            for option in lines[i + 1 :]:
                if option.strip() and not option.startswith((" ", "\t")):
                    break
                text = option.strip()
                if text.startswith("members:"):
                    members = []
                elif members is not None and text.startswith("- "):
                    members.append(text[2:].strip())
                elif members is not None and text:
                    break
            blocks.append((m.group(1), None if members is None else tuple(members)))
    return blocks


def api_definitions(repo: Path = REPO) -> list[Definition]:
    """The public definitions the API reference renders (``--api``), in page order.

    Parameters
    ----------
    repo : Path
        The checkout, with ``pyproject.toml`` and ``docs/api/``.

    Returns
    -------
    list[Definition]
        The definitions of every block's module that the block renders: its listed members
        and their public members, or, without a list, every public definition of the module.

    Raises
    ------
    ValueError
        When a block names a module with no source file, or a member the module does not define.
    """
    out: list[Definition] = []
    for module, members in api_blocks(repo / "docs" / "api"):
        found = definitions(module_file(module, repo))
        if members is None:
            out += found
            continue
        for member in members:
            chosen = [d for d in found if d.name == member or d.name.startswith(member + ".")]
            if not chosen and member in module_data(module_file(module, repo)):
                continue  # a module-level constant: rendered with its value, no sections
            if not chosen:
                raise ValueError(f"docs/api: {module}.{member} is not a definition of the module")
            out += chosen
    return out


def main(argv: list[str]) -> int:
    """Print the coverage per file (and ``--missing``: what lacks).

    Parameters
    ----------
    argv : list[str]
        The command line's arguments: module files, ``--api``, ``--missing``.

    Returns
    -------
    int
        The exit status: 0 (the count is a report, not a check: ``tests/test_docstrings.py``
        is the check).
    """
    show_missing = "--missing" in argv
    files = [Path(a).resolve() for a in argv if a not in ("--missing", "--api")]
    if "--api" in argv:
        chosen = api_definitions()
        if files:
            names = {f.relative_to(REPO).as_posix() for f in files}
            chosen = [d for d in chosen if d.file in names]
        by_file: dict[str, list[Definition]] = {}
        for d in chosen:
            by_file.setdefault(d.file, []).append(d)
        groups = list(by_file.values())
    else:
        if not files:
            files = sorted(p for pkg in PACKAGES for p in (REPO / pkg).rglob("*.py"))
        groups = [definitions(path) for path in files]
    total = complete = 0
    for found in groups:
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
