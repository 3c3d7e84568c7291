"""The documentation's generated parts: every results table and figure link, from the data.

The committed data under ``docs/results/`` (``metrics.json``, ``runs.parquet``,
``summary.json``, ...) is the one source of the figures the documentation quotes. A page (any
Markdown file under ``docs/``, and ``README.md``) holds *generated blocks*::

    <!-- generated: NAME ARG ... -->
    | the table, or the figure links, that NAME renders from the data |
    <!-- end generated -->

and the prose around them is written by hand. Each NAME is a renderer of one of the report
tools (``tools/*_report.py``, their ``BLOCKS``); the campaigns' ``summary.md`` and
``faults.md``, and the learned policy's ``summary.md``, are generated whole (their ``files``).

    python tools/pages.py           rewrite every block and generated file from the data
    python tools/pages.py --check   exit 1 naming every page that differs (no writes)

``tests/results/test_results_pages.py`` runs the check: a number in a page that is not the
data's number fails it. The report tools that rerun simulations write the data; this writes the
pages from it and runs no simulation.
"""

from __future__ import annotations

import ast
import difflib
import os
import re
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TOOLS = Path(__file__).resolve().parent
BLOCK = re.compile(
    r"(?P<open><!-- generated: (?P<spec>[^\n]*?) -->\n)"
    r"(?P<body>.*?)"
    r"(?P<close><!-- end generated -->)",
    re.DOTALL,
)
"""One generated block: its opening marker (name and arguments), its text, its closing marker."""


@dataclass(frozen=True)
class Context:
    """Where a block is rendered: the data's root folder and the page that holds the block.

    Parameters
    ----------
    results : Path
        The results folder (``docs/results``) the renderers read.
    page : Path
        The Markdown file the block is in; figure links are made relative to its folder.
    repo : Path
        The checkout whose tests and benchmarks the pages list.
    """

    results: Path
    page: Path
    repo: Path = REPO

    def link(self, relative: str) -> str:
        """A link from the page to ``results/relative``; the file must exist.

        Parameters
        ----------
        relative : str
            A path under the results folder, with ``/`` separators.

        Returns
        -------
        str
            The path relative to the page's folder, with ``/`` separators.
        """
        target = self.results / relative
        if not target.is_file():
            raise FileNotFoundError(f"{self.page}: a generated link names {target}: no such file")
        return os.path.relpath(target, self.page.parent).replace(os.sep, "/")


Renderer = Callable[..., str]


def figure_block(context: Context, path: str, *caption: str) -> str:
    """A figure of the data: ``![caption](link)``, the link relative to the page.

    Parameters
    ----------
    context : Context
        The results folder and the page.
    path : str
        The figure's path under the results folder (it must exist).
    *caption : str
        The caption's words.

    Returns
    -------
    str
        The Markdown image.
    """
    return f"![{' '.join(caption)}]({context.link(path)})"


def _summary(path: Path) -> str:
    """A module's docstring's first paragraph, on one line ('' when it has none)."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    return " ".join(doc.split("\n\n")[0].split())


def _command(path: Path) -> str:
    """The ``python`` command of a module docstring's first literal (``::``) block."""
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        if line.rstrip().endswith("::"):
            block = []
            for following in lines[i + 1 :]:
                if following.strip() and not following.startswith(" "):
                    break
                if following.strip():
                    block.append(following.strip())
            return next((c for c in block if "python" in c), block[0] if block else "")
    return ""


def test_files_block(context: Context) -> str:
    """Every test file (``tests/**/test_*.py``) and what it proves: its docstring's first
    paragraph. A test file without a docstring fails the build of this table."""
    lines = ["| test file | what it proves |", "| --- | --- |"]
    for path in sorted((context.repo / "tests").rglob("test_*.py")):
        summary = _summary(path)
        name = path.relative_to(context.repo).as_posix()
        if not summary:
            raise ValueError(f"{name}: a test file needs a docstring saying what it proves")
        cell = summary.replace("|", "\\|")
        lines.append(f"| `{name}` | {cell} |")
    return "\n".join(lines)


def benchmarks_block(context: Context) -> str:
    """Every benchmark (``benchmarks/*.py``): what it measures and the command that runs it,
    from its docstring."""
    lines = ["| benchmark | what it measures | run it |", "| --- | --- | --- |"]
    for path in sorted((context.repo / "benchmarks").glob("*.py")):
        summary = _summary(path)
        name = path.relative_to(context.repo).as_posix()
        if not summary:
            raise ValueError(f"{name}: a benchmark needs a docstring saying what it measures")
        command = _command(path)
        lines.append(f"| `{name}` | {summary} | {f'`{command}`' if command else ''} |")
    return "\n".join(lines)


BLOCKS = {"figure": figure_block, "test-files": test_files_block, "benchmarks": benchmarks_block}
"""The blocks any page may use: a figure of the data, the test files, the benchmarks."""


def _tools() -> list:
    """The report tools' modules, imported from this folder (tools/ is not installed)."""
    if str(TOOLS) not in sys.path:
        sys.path.insert(0, str(TOOLS))
    import benchmark_report
    import campaign_report
    import fault_campaign_report
    import fault_report
    import policy_report
    import report
    import sensing_report
    import survey_report
    import tuning_report

    return [
        report,
        campaign_report,
        fault_campaign_report,
        fault_report,
        policy_report,
        sensing_report,
        survey_report,
        tuning_report,
        benchmark_report,
    ]


def renderers() -> dict[str, Renderer]:
    """Every block name and its renderer, from the report tools' ``BLOCKS``.

    Returns
    -------
    dict[str, Renderer]
        Name → a function of ``(Context, *args)`` that returns the block's Markdown.
    """
    table: dict[str, Renderer] = dict(BLOCKS)
    for module in _tools():
        for name, renderer in module.BLOCKS.items():
            if name in table:
                raise ValueError(f"block {name!r} is defined twice (in {module.__name__})")
            table[name] = renderer
    return table


def generated_files(results: Path) -> dict[Path, str]:
    """The pages generated whole (the campaigns' ``summary.md`` and ``faults.md``).

    Parameters
    ----------
    results : Path
        The results folder the files are rendered from, and live in.

    Returns
    -------
    dict[Path, str]
        Path → its full text.
    """
    files: dict[Path, str] = {}
    for module in _tools():
        files.update(getattr(module, "files", lambda _: {})(results))
    return files


def pages(repo: Path = REPO) -> Iterator[Path]:
    """The Markdown pages that may hold generated blocks: README.md and every page of docs/."""
    yield repo / "README.md"
    yield from sorted((repo / "docs").rglob("*.md"))


def render_page(text: str, context: Context, table: dict[str, Renderer] | None = None) -> str:
    """The page's text with every generated block rendered again from the data.

    Parameters
    ----------
    text : str
        The page as it is.
    context : Context
        The results folder and the page's path.
    table : dict[str, Renderer], optional
        The renderers (default: :func:`renderers`).

    Returns
    -------
    str
        The page with each block's body replaced; the prose is untouched.
    """
    table = renderers() if table is None else table

    def one(match: re.Match) -> str:
        name, *args = match["spec"].split()
        if name not in table:
            raise KeyError(f"{context.page}: unknown generated block {name!r}")
        body = table[name](context, *args).rstrip("\n") + "\n"
        return match["open"] + body + match["close"]

    return BLOCK.sub(one, text)


def figure_links(text: str) -> list[str]:
    """The targets of the Markdown images in a page's generated blocks."""
    return [
        link
        for block in BLOCK.finditer(text)
        for link in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", block["body"])
    ]


def block_names(text: str) -> list[str]:
    """The names of the generated blocks in a page, in order."""
    return [m["spec"].split()[0] for m in BLOCK.finditer(text)]


def expected(repo: Path = REPO, results: Path | None = None) -> dict[Path, str]:
    """Every generated page and the text it must have: the pages with blocks, and the files
    generated whole.

    Parameters
    ----------
    repo : Path
        The checkout whose pages are rendered.
    results : Path, optional
        The data folder (default ``repo/docs/results``).

    Returns
    -------
    dict[Path, str]
        Page → its regenerated text.
    """
    results = repo / "docs" / "results" if results is None else results
    table = renderers()
    out: dict[Path, str] = {}
    for page in pages(repo):
        text = page.read_text(encoding="utf-8")
        if BLOCK.search(text):
            out[page] = render_page(text, Context(results, page), table)
    for path, text in generated_files(results).items():
        out[path] = text
    return out


def differences(repo: Path = REPO) -> list[str]:
    """A unified diff per page whose committed text is not its regenerated text."""
    diffs = []
    for page, text in expected(repo).items():
        committed = page.read_text(encoding="utf-8") if page.is_file() else ""
        if committed != text:
            name = str(page.relative_to(repo))
            diffs.append(
                "".join(
                    difflib.unified_diff(
                        committed.splitlines(keepends=True),
                        text.splitlines(keepends=True),
                        f"{name} (committed)",
                        f"{name} (from the data)",
                    )
                )
            )
    return diffs


def main(argv: list[str] | None = None) -> int:
    """Rewrite the pages (or ``--check`` them); the exit status."""
    args = sys.argv[1:] if argv is None else argv
    if args == ["--check"]:
        diffs = differences()
        for diff in diffs:
            print(diff)
        return 1 if diffs else 0
    if args:
        print("usage: python tools/pages.py [--check]", file=sys.stderr)
        return 2
    for page, text in expected().items():
        if not page.is_file() or page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")
            print(f"wrote {page.relative_to(REPO)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
