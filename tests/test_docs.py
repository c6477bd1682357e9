"""The README and the manual cannot drift from the code: every command they show names a script that
exists and flags that script's parser has, every flag of every script has help that shows its default,
every script's --help prints help and exits, and the quick snippets run as written."""

from __future__ import annotations

import json
import re
import shlex
import subprocess
import sys
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
SCRIPTS = [
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "training").glob("*.py")),
    *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "benchmarks").glob("*.py") if p.name != "common.py"),
    "uav_mujoco/export.py",
    "uav_mujoco/preview.py",
]
EXTERNAL_MODULES = {"pytest", "pip", "rl_zoo3.train", "mkdocs", "venv"}


def shell_commands(text: str) -> list[str]:
    """``python …`` commands of the ```bash blocks (continuation lines joined) and of inline code spans."""
    commands = []
    for block in re.findall(r"```bash\n(.*?)```", text, flags=re.S):
        for line in block.replace("\\\n", " ").splitlines():
            for part in re.split(r"&&|;", line):
                part = part.strip()
                if part.startswith("python "):
                    commands.append(part)
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    commands += [span for span in re.findall(r"`(python [^`]+)`", prose)]
    return commands


def script_of(tokens: list[str]) -> str | None:
    """The repository script a ``python …`` command runs, or None for another tool (pytest, pip, …)."""
    if tokens[1] == "-m":
        if len(tokens) < 3:
            return None  # prose such as "run with `python -m`"
        module = tokens[2]
        if module.split(".")[0] != "uav_mujoco":
            assert module in EXTERNAL_MODULES, f"unknown module in a docs command: {module}"
            return None
        return module.replace(".", "/") + ".py"
    return tokens[1]


def documented() -> list[tuple[str, str, list[str]]]:
    rows = []
    for path in DOC_FILES:
        for command in shell_commands(path.read_text()):
            tokens = shlex.split(command, comments=True)
            script = script_of(tokens)
            if script is not None:
                flags = [t.split("=")[0] for t in tokens[2:] if t.startswith("--")]
                rows.append((str(path.relative_to(ROOT)), script, flags))
    return rows


@cache
def probe(script: str) -> dict:
    """The script's parser as tests/help_probe.py reads it (the script does not run)."""
    out = subprocess.run(
        [sys.executable, str(ROOT / "tests" / "help_probe.py"), script],
        capture_output=True, text=True, timeout=120, cwd=ROOT, check=False,
    )  # fmt: skip
    assert out.returncode == 0 and out.stdout.strip(), f"{script}: {out.stderr[-1500:]}"
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_docs_show_commands_of_many_scripts():
    rows = documented()
    scripts = {script for _, script, _ in rows}
    assert len(rows) >= 40 and {"training/run_curriculum.py", "training/evaluate.py", "uav_mujoco/export.py"} <= scripts


def test_every_documented_command_names_an_existing_script_and_its_flags():
    problems = []
    for where, script, flags in documented():
        if not (ROOT / script).is_file():
            problems.append(f"{where}: {script} does not exist")
            continue
        known = {flag for action in probe(script)["actions"] for flag in action["flags"]}
        problems += [f"{where}: {script} has no flag {flag}" for flag in flags if flag not in known]
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_flag_has_help_that_shows_its_default(script):
    missing = [
        action["flags"]
        for action in probe(script)["actions"]
        if action["flags"] and not action["suppressed"] and "default" not in action["help"]
    ]
    assert not missing, f"{script}: flags without help showing a default: {missing}"


@pytest.mark.parametrize("script", SCRIPTS)
def test_help_prints_help_and_exits(script):
    from uav_mujoco.cli_help import script_command

    out = subprocess.run(
        [*script_command(script, ROOT), "--help"], capture_output=True, text=True, timeout=120, cwd=ROOT, check=False
    )
    assert out.returncode == 0 and out.stdout.startswith("usage:"), out.stdout[:300] + out.stderr[-1000:]


def test_a_flag_that_does_not_exist_is_caught():
    rows = [("x.md", "training/evaluate.py", ["--no-such-flag"])]
    known = {flag for action in probe("training/evaluate.py")["actions"] for flag in action["flags"]}
    assert [flag for _, _, flags in rows for flag in flags if flag not in known] == ["--no-such-flag"]
    assert shell_commands("```bash\npython a.py --x 1 \\\n  --y 2  # note\n```\nand `python b.py --z`") == [
        "python a.py --x 1    --y 2  # note",
        "python b.py --z",
    ]


def python_blocks(path: Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


def test_the_readme_env_snippet_runs():
    snippet = next(b for b in python_blocks(ROOT / "README.md") if "gym.make(" in b)
    scope: dict = {}
    exec(compile(snippet, "README.md", "exec"), scope)
    assert scope["obs"]["map"].shape == (1, 15, 15, 15)


def printed_outcome(snippet: str) -> list[str]:
    """What the snippet's ``print(...)  # A B: ...`` line says it prints (the words before the colon)."""
    comment = next(line for line in snippet.splitlines() if line.startswith("print(")).split("#", 1)[1]
    return comment.split(":", 1)[0].split()


def test_the_readme_snippet_flies_the_committed_dqn_in_perm6_to_the_outcome_it_states(capsys):
    snippet = next(b for b in python_blocks(ROOT / "README.md") if "load_policy(" in b)
    assert len([line for line in snippet.splitlines() if line.strip()]) <= 8
    exec(compile(snippet, "README.md", "exec"), {})
    assert capsys.readouterr().out.split() == printed_outcome(snippet)


def test_the_getting_started_policy_snippet_prints_the_outcome_it_states(capsys):
    snippet = next(b for b in python_blocks(ROOT / "docs" / "getting-started.md") if "load_policy(" in b)
    exec(compile(snippet, "getting-started.md", "exec"), {})
    assert capsys.readouterr().out.split() == printed_outcome(snippet)


def test_the_readme_export_command_writes_a_loadable_scene(tmp_path):
    import mujoco

    readme = shell_commands((ROOT / "README.md").read_text())
    command = next(c for c in readme if "uav_mujoco.export" in c and "--permutation" in c)
    tokens = shlex.split(command, comments=True)
    tokens[tokens.index("--out") + 1] = str(tmp_path / "scene")
    out = subprocess.run([sys.executable, *tokens[1:]], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-1500:]
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "scene" / "scene.xml"))
    assert model.nbody > 2
