"""The one resolver of shipped names: scenarios, campaigns and tunings by name or by path.

The shipped files are package data beside ``odin_sim.runs``: ``runs/scenarios/<name>.toml``,
``runs/campaigns/<name>.toml`` and ``runs/tuning/<name>.toml``. A user names one by its name
(``paper-constant``) or gives the path of any TOML file of the same kind. The rules are the
same for every kind (:meth:`Shipped.resolve`):

1. an existing file is that file (``~`` expanded), whatever its name;
2. text that looks like a path (a ``/`` or ``\\``, or ending in ``.toml``) and is not a file
   is "no such file" (or "is a directory"): it is never taken for a name;
3. a name (letters, digits, ``_`` and ``-``) of a shipped file is that file;
4. anything else is "unknown <kind>", listing the shipped names.

A name or path written inside another file (a campaign's or a tuning's ``scenario``) is
relative to that file (:meth:`Shipped.reference`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from odin_sim.common.validation import describe
from odin_sim.runs.config.toml import ErrorFactory, InputFileError
from odin_sim.runs.errors import expand_user, is_dir, is_file

RUNS_DIR: Path = Path(__file__).resolve().parents[1]
"""The folder of ``odin_sim.runs``, where the shipped TOML folders are."""

_NAME = re.compile(r"^[A-Za-z0-9_\-]+$")


def looks_like_path(text: str) -> bool:
    """Whether ``text`` is meant as a path, not a shipped name.

    Parameters
    ----------
    text : str
        A name or path as the user wrote it.

    Returns
    -------
    bool
        True when it holds a ``/`` or ``\\`` or ends with ``.toml``.
    """
    return "/" in text or "\\" in text or text.endswith(".toml")


@dataclass(frozen=True)
class Shipped:
    """One kind of shipped file: its word in messages and its folder.

    Attributes
    ----------
    kind : str
        ``"scenario"``, ``"campaign"`` or ``"tuning"``.
    folder : Path
        The folder of its ``.toml`` files.
    """

    kind: str
    folder: Path

    def names(self) -> tuple[str, ...]:
        """The shipped names, sorted.

        Returns
        -------
        tuple[str, ...]
            The stems of the folder's ``.toml`` files.
        """
        return tuple(sorted(p.stem for p in self.folder.glob("*.toml")))

    def _find(self, text: str) -> tuple[Path | None, str]:
        """(the file, "") or (None, why there is none)."""
        candidate = expand_user(Path(text))
        if is_file(candidate):
            return candidate.resolve(), ""
        if looks_like_path(text):
            what = "is a directory" if is_dir(candidate) else "no such file"
            return None, f"{what} (expected a {self.kind} .toml file)"
        shipped = self.folder / f"{text}.toml"
        if _NAME.match(text) and is_file(shipped):
            return shipped.resolve(), ""
        names = ", ".join(self.names()) or "none"
        return None, f"unknown {self.kind} (shipped: {names}; or give the path of a .toml file)"

    def resolve(self, name_or_path: str | Path, error: type[InputFileError]) -> Path:
        """The absolute file of a shipped name or of an existing path.

        Parameters
        ----------
        name_or_path : str or Path
            An existing file (``~`` expanded) wins over a shipped name.
        error : type[InputFileError]
            The kind's error class.

        Returns
        -------
        Path
            The file, absolute.

        Raises
        ------
        error : ``error(name_or_path, None, reason)`` when there is none
        """
        text = str(name_or_path)
        path, reason = self._find(text)
        if path is None:
            raise error(text, None, reason)
        return path

    def reference(self, value: object, field: str, referrer: Path, error: ErrorFactory) -> str:
        """A name or path written at ``field`` of the file ``referrer`` (a relative path is
        relative to that file): the shipped name, or the absolute path of another file.

        Parameters
        ----------
        value : object
            The raw value (a non-empty string expected).
        field : str
            Its dotted field, for the error.
        referrer : Path
            The file it is written in.
        error : ErrorFactory
            That file's ``error(field, reason)``.

        Returns
        -------
        str
            The shipped name, or the absolute path of another file.

        Raises
        ------
        error(field, reason) : not a string, or no such file or name
        """
        if not isinstance(value, str) or not value:
            raise error(field, f"expected a {self.kind} name or path, got {describe(value)}")
        text = value
        if looks_like_path(text):
            relative = expand_user(referrer.parent / text)
            if not Path(text).is_absolute() and is_file(relative):
                text = str(relative)
        path, reason = self._find(text)
        if path is None:
            raise error(field, f"{reason} ({value!r})")
        return path.stem if path.parent == self.folder.resolve() else str(path)

    def is_shipped(self, path: Path) -> bool:
        """Whether ``path`` (absolute) is one of the shipped files.

        Parameters
        ----------
        path : Path
            An absolute file path.

        Returns
        -------
        bool
            True when it lies directly in ``folder``.
        """
        return path.parent == self.folder.resolve()


SCENARIOS = Shipped("scenario", RUNS_DIR / "scenarios")
CAMPAIGNS = Shipped("campaign", RUNS_DIR / "campaigns")
TUNINGS = Shipped("tuning", RUNS_DIR / "tuning")
