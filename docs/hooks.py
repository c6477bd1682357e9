"""mkdocs hooks: the repository's renders and result files served beside the pages, and the CLI reference
written from the scripts' own ``--help``.

A page links a repository file by its path relative to the page in the repository
(``../results/evaluation/x.csv`` from ``docs/``); the files are added to the site under its root and the
links rewritten to match, so a link works both on the Markdown in the repository and in the built
site. ``<!-- cli: training/evaluate.py -->`` on a line of its own becomes that script's ``--help``.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parent.parent
SERVED = ("renders", "results/evaluation", "results/ablation", "results/benchmarks", "results/sweeps",
          "results/evidence", "results/policies")
SUFFIXES = {".gif", ".png", ".mp4", ".csv", ".json", ".txt", ".toml", ".md"}
CLI = re.compile(r"^<!-- cli: (\S+) -->$", re.MULTILINE)


def on_files(files, config):
    for folder in SERVED:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES:
                rel = path.relative_to(ROOT).as_posix()
                files.append(File(rel, src_dir=str(ROOT), dest_dir=config["site_dir"],
                                  use_directory_urls=config["use_directory_urls"]))
    return files


def help_text(script: str) -> str:
    env = dict(os.environ, COLUMNS="100", PYTHONPATH=str(ROOT))
    from uav_mujoco.cli_help import script_command

    command = script_command(script, ROOT) + ["--help"]
    out = subprocess.run(command, capture_output=True, text=True, env=env, cwd=ROOT, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{script} --help exited {out.returncode}: {out.stderr.strip()[-500:]}")
    return out.stdout.rstrip()


def site_links(markdown: str) -> str:
    """Markdown links written for the repository (``](../results/x)``) take one ``../`` less in the site,
    where the served files sit under the site root, not beside docs/. (Raw HTML such as ``<video src>``
    needs no change: with directory URLs a page sits one folder deeper than its Markdown file.)"""
    roots = "|".join(sorted({folder.split("/")[0] for folder in SERVED}))
    return re.sub(rf"\]\(((?:\.\./)*)\.\./((?:{roots})/)", r"](\1\2", markdown)


def on_page_markdown(markdown, page, config, files):
    markdown = CLI.sub(lambda m: "```text\n" + help_text(m.group(1)) + "\n```", markdown)
    return site_links(markdown)
