"""The one controller table: every controller by name, built-in or plug-in, found one way.

Controllers are :class:`odin_sim.control.interface.Controller` objects found through the
entry-point group ``odin_sim.controllers`` (:data:`ENTRY_POINT_GROUP`). The four built-in
controllers are registered there by this project's own ``pyproject.toml``, exactly as an
installed third-party package registers its own::

    [project.entry-points."odin_sim.controllers"]
    my_controller = "my_package.my_module:CONTROLLER"

A controller in a plain file is named ``path/to/file.py:NAME`` (``NAME`` the module attribute
holding the ``Controller``); loading it also adds it to this process's table under its
``Controller.name``, so that scenarios and results can refer to it by that name.
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

from odin_sim.control.interface import Controller, ControllerError

ENTRY_POINT_GROUP = "odin_sim.controllers"
"""The entry-point group that lists controllers."""

PAPER_CONTROLLERS: tuple[str, ...] = ("smc", "fuzzy_smc", "stsmc", "region_stsmc")
"""The paper's four controllers, in the order of its tables (``odin-sim compare``'s default)."""

_LOADED: dict[str, Controller] = {}
"""Controllers loaded in this process, by name and by file spec."""


def _entry_points() -> dict[str, metadata.EntryPoint]:
    return {ep.name: ep for ep in metadata.entry_points(group=ENTRY_POINT_GROUP)}


def installed_names() -> tuple[str, ...]:
    """Names of the installed controllers: the paper's four first, then the others sorted.

    Returns
    -------
    tuple[str, ...]
        The names of the entry points of :data:`ENTRY_POINT_GROUP`.
    """
    names = set(_entry_points())
    return tuple(n for n in PAPER_CONTROLLERS if n in names) + tuple(
        sorted(names - set(PAPER_CONTROLLERS))
    )


def registered_names() -> tuple[str, ...]:
    """Installed controllers and those loaded from files in this process.

    Returns
    -------
    tuple[str, ...]
        :func:`installed_names`, then the names of file plug-ins loaded so far, sorted.
    """
    installed = installed_names()
    loaded = sorted({c.name for c in _LOADED.values()} - set(installed))
    return installed + tuple(loaded)


CONTROLLER_NAMES: tuple[str, ...] = installed_names()
"""The installed controllers' names, read once at import (``registered_names()`` is live)."""


def is_file_spec(spec: str) -> bool:
    """Whether ``spec`` names a controller in a file (``path/to/file.py:NAME``).

    Parameters
    ----------
    spec : str
        A controller's name or file spec.

    Returns
    -------
    bool
        True when ``spec`` is ``<something>.py:<attribute>``.
    """
    path, sep, _attr = spec.rpartition(":")
    return bool(sep) and path.endswith(".py")


def _check(controller: object, origin: str) -> Controller:
    if not isinstance(controller, Controller):
        raise ControllerError(
            f"{origin}: expected an odin_sim.control.interface.Controller, "
            f"got {type(controller).__name__}"
        )
    return controller


def _load_file(spec: str) -> Controller:
    path_text, _, attribute = spec.rpartition(":")
    path = Path(path_text).expanduser().resolve()
    if not path.is_file():
        raise ControllerError(f"controller {spec!r}: no such file {path_text}")
    if not attribute.isidentifier():
        raise ControllerError(
            f"controller {spec!r}: expected path/to/file.py:NAME with NAME a Python identifier"
        )
    digest = hashlib.sha256(str(path).encode()).hexdigest()[:12]
    module_name = f"odin_sim_plugin_{path.stem}_{digest}"
    module = sys.modules.get(module_name)
    if module is None:
        module_spec = importlib.util.spec_from_file_location(module_name, path)
        if module_spec is None or module_spec.loader is None:
            raise ControllerError(f"controller {spec!r}: cannot import {path}")
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[module_name] = module  # numba's cache and pickling find it by name
        try:
            module_spec.loader.exec_module(module)
        except ControllerError as exc:
            del sys.modules[module_name]
            raise ControllerError(f"controller {spec!r}: {exc}") from None
        except Exception as exc:
            del sys.modules[module_name]
            raise ControllerError(
                f"controller {spec!r}: importing {path} failed: {type(exc).__name__}: {exc}"
            ) from None
    if not hasattr(module, attribute):
        raise ControllerError(f"controller {spec!r}: {path.name} defines no {attribute!r}")
    controller = _check(getattr(module, attribute), f"controller {spec!r}")
    installed = _entry_points().get(controller.name)
    if installed is not None and installed.value != f"{module.__name__}:{attribute}":
        raise ControllerError(
            f"controller {spec!r}: its name {controller.name!r} is already taken by an installed "
            "controller; give it another name"
        )
    return controller


def _load_entry_point(name: str) -> Controller:
    entry_point = _entry_points().get(name)
    if entry_point is None:
        known = ", ".join(registered_names()) or "none"
        raise ControllerError(
            f"unknown controller {name!r} (expected one of: {known}, or path/to/file.py:NAME)"
        )
    try:
        loaded: Any = entry_point.load()
    except ControllerError as exc:
        raise ControllerError(f"controller {name!r} ({entry_point.value}): {exc}") from None
    except Exception as exc:
        raise ControllerError(
            f"controller {name!r}: loading {entry_point.value} failed: {type(exc).__name__}: {exc}"
        ) from None
    controller = _check(loaded, f"controller {name!r} ({entry_point.value})")
    if controller.name != name:
        raise ControllerError(
            f"controller {name!r} ({entry_point.value}): the object is named {controller.name!r}"
        )
    return controller


def load_controller(spec: str) -> Controller:
    """The controller named ``spec``: an installed name or ``path/to/file.py:NAME``.

    Loaded once per process: a second call with the same spec (or the loaded controller's
    name) returns the same object.

    Parameters
    ----------
    spec : str
        An installed controller's name (``odin-sim list``) or ``path/to/file.py:NAME``, the
        module attribute ``NAME`` of that file holding a :class:`Controller`.

    Returns
    -------
    Controller
        The controller's declaration (gains, state size, kernel).

    Raises
    ------
    ControllerError
        One line saying what was expected: unknown name, missing file, not a Controller, …
    """
    if not isinstance(spec, str) or not spec:
        raise ControllerError(f"controller: expected a name or path/to/file.py:NAME, got {spec!r}")
    found = _LOADED.get(spec)
    if found is not None:
        return found
    controller = _load_file(spec) if is_file_spec(spec) else _load_entry_point(spec)
    _LOADED[spec] = controller
    _LOADED.setdefault(controller.name, controller)
    return controller


def check_name(spec: str) -> str:
    """``spec`` if it names a loadable controller, else ControllerError (kept for callers).

    Parameters
    ----------
    spec : str
        As for :func:`load_controller`.

    Returns
    -------
    str
        ``spec`` itself.
    """
    load_controller(spec)
    return spec


def make_gains(spec: str, overrides: Mapping[str, object] | None = None) -> object:
    """The gain object of controller ``spec``: its defaults with ``overrides`` applied.

    Parameters
    ----------
    spec : str
        As for :func:`load_controller`.
    overrides : Mapping[str, object], optional
        Gain field name → value, in the field's unit (its dataclass says it).

    Returns
    -------
    object
        The controller's frozen gains dataclass, validated.

    Raises
    ------
    ValueError
        For an unknown controller or gain name, or an invalid value (the message names it).
    """
    return load_controller(spec).make_gains(overrides)


def controller_table() -> list[tuple[str, str]]:
    """(name, description) of every registered controller, for ``odin-sim list``.

    Returns
    -------
    list[tuple[str, str]]
        In the order of :func:`registered_names`.
    """
    return [(name, load_controller(name).description) for name in registered_names()]
