"""What a study folder under results/ holds (its note, its logs, its launcher) and how its agents are named.

A study folder (results/table1_v1, results/budget_v1, ...) has `launch.py` (the commands), `note.md` (hand-written: its
first line `# <the study's question>` titles the generated README.md, and a first paragraph `**Answer:** ...` is the
study's line in the index, results/README.md), `data/` (what the aggregation collected), the plots, `LOG.md` (written
by the sweep) and, for the sweeps before LOG.md, `sweep_commands.log`.
"""

from __future__ import annotations

import os
from pathlib import Path

LOGS = ("LOG.md", "sweep_commands.log")  # the sweep's log, and the one it kept before LOG.md
ANSWER = "**Answer:**"
NOT_STUDIES = ("tools", "speed")  # results/'s code and benchmarks, beside the studies


def is_perception(agent: str) -> bool:
    """ppo_perception and its variants and forks (ppo_perception__masks_gt, ppo_perception_depth): the agents that
    take the perception flags, whose weights the README lists and whose ablations it tables."""
    return agent.startswith("ppo_perception")


def read_note(study_dir: str) -> tuple[str, str, str]:
    """(title, answer, body) of study_dir/note.md: the title without its '# ', the answer paragraph without its
    marker ('' where there is none), and the rest of the note (the answer paragraph kept in it)."""
    path = Path(study_dir, "note.md")
    text = path.read_text().strip() if path.is_file() else ""
    title = ""
    if text.startswith("# "):
        title, _, text = text.partition("\n")
        title, text = title[2:].strip(), text.strip()
    first = text.split("\n\n", 1)[0]
    answer = " ".join(first[len(ANSWER) :].split()) if first.startswith(ANSWER) else ""
    return title, answer, text


def logs_of(study_dir: str) -> list[str]:
    """The logs of the sweeps that made the study's runs, as paths under study_dir."""
    return [os.path.join(study_dir, name) for name in LOGS if os.path.isfile(os.path.join(study_dir, name))]


def launcher_command(study_dir: str) -> str | None:
    """`python -m results.<study>.launch` where study_dir has a launch.py (study_dir relative to the repository
    root, as the commands run), else None."""
    if not os.path.isfile(os.path.join(study_dir, "launch.py")):
        return None
    return "python -m " + os.path.normpath(study_dir).replace(os.sep, ".") + ".launch"


def studies_in(results_dir: str) -> list[str]:
    """The study folders of results_dir: every subfolder with a note.md or a data/ (not tools/ or speed/)."""
    found = []
    for name in sorted(os.listdir(results_dir)) if os.path.isdir(results_dir) else []:
        path = os.path.join(results_dir, name)
        if name in NOT_STUDIES or not os.path.isdir(path):
            continue
        if os.path.isfile(os.path.join(path, "note.md")) or os.path.isdir(os.path.join(path, "data")):
            found.append(path)
    return found
