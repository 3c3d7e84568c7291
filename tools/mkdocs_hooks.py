"""MkDocs hooks of the documentation site (``mkdocs.yml``: ``hooks``).

- The API reference is read from the sources, statically (mkdocstrings' python handler, griffe),
  whether odin-sim is installed or not, editable or not: the repository's folders are mapped
  into the ``odin_sim`` namespace by ``pyproject.toml`` (``package-dir``), which griffe does not
  read, so :func:`on_startup` lays out the same mapping as symbolic links under
  ``build/api-source/odin_sim/`` (``mkdocs.yml``: the handler's ``paths``).
- The vehicle's picture lives once, in the package's assets (``assets/odin.png``, installed
  with the wheel); the site's home page shows it as ``odin.png`` without a second copy in
  ``docs/``.
"""

from __future__ import annotations

import os
import shutil
import tomllib
from pathlib import Path

from mkdocs.structure.files import File, Files

REPO = Path(__file__).resolve().parents[1]
PICTURE = REPO / "assets" / "odin.png"
API_SOURCE = REPO / "build" / "api-source"
"""The ``odin_sim`` namespace as installed, made of links to the repository's folders."""


def api_source_tree(repo: Path = REPO, target: Path = API_SOURCE) -> Path:
    """Lay out ``pyproject.toml``'s package-dir mapping under ``target`` as symbolic links.

    Parameters
    ----------
    repo : Path
        The checkout, with ``pyproject.toml``.
    target : Path
        The folder to hold ``odin_sim/`` (replaced).

    Returns
    -------
    Path
        ``target``.
    """
    mapping = tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"
    ]
    shutil.rmtree(target, ignore_errors=True)
    for package, folder in mapping.items():
        link = target.joinpath(*package.split("."))
        link.parent.mkdir(parents=True, exist_ok=True)
        os.symlink(repo / folder, link, target_is_directory=True)
    return target


def on_startup(command: str, dirty: bool) -> None:
    """Lay out the API sources before mkdocstrings' handler reads its ``paths``."""
    api_source_tree()


def on_files(files: Files, config) -> Files:
    """Add ``assets/odin.png`` to the site's files as ``odin.png``.

    Parameters
    ----------
    files : Files
        The files MkDocs found in ``docs_dir``.
    config : MkDocsConfig
        The site's configuration.

    Returns
    -------
    Files
        The same files, with the picture.
    """
    files.append(File.generated(config, "odin.png", abs_src_path=str(PICTURE)))
    return files
