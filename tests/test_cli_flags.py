"""The dataclass-to-argparse bridge (``uav_mujoco.cli_help``): each flag declared once, as a field."""

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from uav_mujoco.cli_help import HelpFormatter, add_flags, flag, flag_options, parsed


@dataclass(frozen=True)
class Flags:
    count: int = flag(3, "how many", run_field="n")
    rate: float = flag(0.5, "a rate")
    folder: Path | None = flag(None, "a folder", metavar="DIR")
    mode: str = flag("a", "a mode", choices=("a", "b"))
    quiet: bool = flag(False, "no output", resumable=True)
    item: tuple[str, ...] = flag((), "repeatable", metavar="X")


def _parse(*argv: str) -> Flags:
    p = argparse.ArgumentParser(formatter_class=HelpFormatter)
    add_flags(p, Flags)
    return parsed(Flags, p.parse_args(list(argv)))


def test_fields_become_typed_flags_with_their_defaults():
    assert _parse() == Flags()
    got = _parse(
        "--count", "7", "--rate", "0.25", "--folder", "x", "--mode", "b", "--quiet", "--item", "u", "--item", "v"
    )
    assert got == Flags(count=7, rate=0.25, folder=Path("x"), mode="b", quiet=True, item=("u", "v"))
    assert _parse() == Flags()  # a repeated flag's default list is not shared between parses


def test_bad_values_are_refused_by_the_parser(capsys):
    for argv in (["--count", "x"], ["--mode", "c"], ["--rate", "fast"]):
        with pytest.raises(SystemExit):
            _parse(*argv)
    assert "invalid choice: 'c'" in capsys.readouterr().err


def test_each_flag_shows_its_default_and_keeps_its_options():
    p = argparse.ArgumentParser(formatter_class=HelpFormatter)
    add_flags(p, Flags)
    text = p.format_help()
    assert "how many (default: 3)" in text and "--folder DIR" in text
    options = flag_options(Flags)
    assert options["--count"]["run_field"] == "n" and options["--quiet"]["resumable"] is True


def test_the_main_job_flags_are_declared_once():
    sys.path.insert(0, str(Path(__file__).parents[1] / "training"))
    try:
        import run_curriculum as script
    finally:
        sys.path.pop(0)
    declared = set(flag_options(script.CurriculumFlags))
    actions = {a.option_strings[0] for a in script.parser()._actions if a.option_strings[0] != "-h"}
    assert actions == declared
    assert set(script.RESUMABLE_FLAGS) == {"--resume", "--no-progress", "--no-video", "--no-compare"}
    assert {"--recipe", "--cap-steps", "--run-dir"} <= set(script.RECIPE_FLAGS)
    assert not hasattr(script, "FIELD_OF_FLAG") and not hasattr(script, "DEFAULT_ARGS")
