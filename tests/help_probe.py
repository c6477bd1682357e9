"""Run a script up to its argument parsing and print its parser's flags as JSON, without running it.

    python tests/help_probe.py training/evaluate.py

``ArgumentParser.parse_known_args`` is replaced before the script runs: the first parser that parses
prints each action (its flags, its help as ``--help`` shows it, whether it is suppressed) and the process
exits 0.
"""

from __future__ import annotations

import argparse
import json
import runpy
import sys


def describe(parser: argparse.ArgumentParser) -> list[dict]:
    formatter = parser._get_formatter()
    rows = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        suppressed = action.help == argparse.SUPPRESS
        text = formatter._expand_help(action) if action.help is not None and not suppressed else ""
        rows.append({"flags": list(action.option_strings), "help": text, "suppressed": suppressed})
    return rows


def probe(self, args=None, namespace=None):
    print(json.dumps({"prog": self.prog, "actions": describe(self)}))
    sys.stdout.flush()
    raise SystemExit(0)


def main() -> None:
    script = sys.argv[1]
    argparse.ArgumentParser.parse_known_args = probe  # type: ignore[method-assign]
    sys.argv = [script]
    if script.endswith(".py") and "/" in script and not script.startswith("uav_mujoco/"):
        sys.path.insert(0, script.rsplit("/", 1)[0])
        runpy.run_path(script, run_name="__main__")
    else:
        runpy.run_module(script.removesuffix(".py").replace("/", "."), run_name="__main__")


if __name__ == "__main__":
    main()
