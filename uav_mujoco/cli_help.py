"""The help layout every command-line script of the project uses.

``HelpFormatter`` keeps a script's module docstring as written (its usage examples) and appends each
flag's default to its help, so ``--help`` shows every default without repeating it by hand.
"""

from __future__ import annotations

import argparse


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The description as written, and ``(default: …)`` after every flag's help."""

    def _get_help_string(self, action):
        text = action.help or ""
        if "default" in text:  # the help already says its default in words (e.g. "default: the preset's")
            return text
        return super()._get_help_string(action)
