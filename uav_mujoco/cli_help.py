"""The help layout every command-line script of the project uses, and flags declared once.

``HelpFormatter`` keeps a script's module docstring as written (its usage examples) and appends each
flag's default to its help, so ``--help`` shows every default without repeating it by hand. ``flag`` /
``add_flags`` / ``parsed`` make a script's flags the fields of one frozen dataclass: each flag's name,
type, default and help are written once, in that field.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import field, fields
from pathlib import Path
from types import UnionType
from typing import Any, Union, get_args, get_origin, get_type_hints


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The description as written, and ``(default: …)`` after every flag's help."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text:  # the help already says its default in words (e.g. "default: the preset's")
            return text
        return super()._get_help_string(action)


# -- flags declared once, as the fields of a frozen dataclass ------------------------------------------
def flag(default: Any, help: str, **options: Any) -> Any:
    """A dataclass field that is one command-line flag: ``--<name-with-dashes>``, its ``default`` and
    ``help``. ``options``: ``choices``, ``metavar``, and what a script wants to know of the flag (e.g.
    ``run_field``: the config field it sets), read back with ``flag_options``."""
    return field(default=default, metadata={"help": help, **options})


def flag_name(name: str) -> str:
    return "--" + name.replace("_", "-")


def flag_options(cls: type) -> dict[str, dict[str, Any]]:
    """``{"--flag": its options}`` of the dataclass ``cls``."""
    return {flag_name(f.name): dict(f.metadata) for f in fields(cls)}


def add_flags(parser: argparse.ArgumentParser, cls: type) -> None:
    """One argparse flag per field of ``cls``: a ``bool`` field is a switch, a ``tuple`` field repeats
    (each use appends), ``X | None`` takes an X; type, default and help come from the field."""
    hints = get_type_hints(cls)
    for f in fields(cls):
        kind = hints[f.name]
        base = [a for a in get_args(kind) if a is not type(None)] if get_origin(kind) in (Union, UnionType) else []
        kind = base[0] if len(base) == 1 else kind
        options = {k: f.metadata[k] for k in ("choices", "metavar") if k in f.metadata}
        name, help_text = flag_name(f.name), f.metadata["help"]
        if kind is bool:
            parser.add_argument(name, action="store_true", help=help_text)
        elif get_origin(kind) is tuple:
            parser.add_argument(name, action="append", default=list(f.default), help=help_text, **options)  # type: ignore[arg-type]
        else:
            parser.add_argument(name, type=kind, default=f.default, help=help_text, **options)


def parsed(cls: type, namespace: argparse.Namespace) -> Any:
    """The ``cls`` instance of parsed arguments (repeated flags as tuples)."""
    values = {f.name: getattr(namespace, f.name) for f in fields(cls)}
    return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def script_command(script: str, root: str | Path) -> list[str]:
    """How to run a repository script given by its path under ``root`` (``training/evaluate.py``), or a
    package module by its file (``uav_mujoco/export.py`` runs as ``python -m uav_mujoco.export``)."""
    if script.startswith("uav_mujoco/"):
        return [sys.executable, "-m", script[:-3].replace("/", ".")]
    return [sys.executable, str(Path(root) / script)]
