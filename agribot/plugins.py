"""Plugins: Python files or modules that register vocabulary (modes, commands, gestures, their
behaviours) before a mission is validated.

A mission names them under ``plugins:`` (README "Adding a command or a mode"); each is imported
once per process, so a mission loaded a thousand times (sweeps, fuzzing) registers its plugin
once and two missions naming the same file share it. A ``.py`` entry is a file, relative to the mission
file's folder unless absolute; any other entry is an importable module name.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from types import ModuleType


class PluginError(Exception):
    """A plugin that could not be found or imported; the message names it and why."""


def plugin_path(spec: str, base: Path | None = None) -> Path | None:
    """The resolved file of a ``.py`` plugin entry (relative to ``base``), None for a module name."""
    if not spec.endswith(".py"):
        return None
    path = Path(spec).expanduser()
    if not path.is_absolute():
        path = (base or Path.cwd()) / path
    return path.resolve()


def load_plugin(spec: str, base: Path | None = None) -> ModuleType:
    """Import the plugin ``spec`` (a ``.py`` file, relative to ``base``, or a module name) unless
    this process already did; returns the module. Raises :class:`PluginError` naming it."""
    path = plugin_path(spec, base)
    if path is None:
        try:
            return importlib.import_module(spec)
        except Exception as exc:  # a plugin's own error, reported with its name
            raise PluginError(f"plugin {spec!r}: {type(exc).__name__}: {exc}") from exc
    for module in list(sys.modules.values()):  # already imported (by this loader or another, e.g. --plugin)
        if getattr(module, "__file__", None) and Path(module.__file__).resolve() == path:  # type: ignore[arg-type]
            return module
    if not path.is_file():
        raise PluginError(f"plugin {spec!r}: no such file {path}")
    digest = hashlib.sha1(str(path).encode()).hexdigest()[:10]
    name = f"agribot_plugin_{path.stem}_{digest}"
    mod_spec = importlib.util.spec_from_file_location(name, path)
    if mod_spec is None or mod_spec.loader is None:
        raise PluginError(f"plugin {spec!r}: {path} cannot be imported")
    module = importlib.util.module_from_spec(mod_spec)
    sys.modules[name] = module
    try:
        mod_spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise PluginError(f"plugin {spec!r}: {type(exc).__name__}: {exc}") from exc
    return module
