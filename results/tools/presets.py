"""The flags every study's runs share, one preset per task version, so that the studies of a version differ only in
what they study: MiniThor, the task, one torch thread (two runs side by side on two cores), an evaluation every 25k
steps on the held-out layouts, 100 final episodes (those random and the oracle play) and, for v2, fp32. Steps and the
studied flags come on top.

    from results.tools.presets import preset
    EXTRA = preset("v2", 204_800)          # "--backend minithor --task v2 --threads 1 ... --total-timesteps 204800"
"""

PRESETS = {
    task: f"--backend minithor --task {task} --threads 1 --eval-interval 25000 --final-eval-episodes 100"
    for task in ("v1", "v2")
}
# v2's tables run over many sessions on whichever CPU each gets: --precision auto would train bf16 on an AMX Xeon and
# fp32 elsewhere, and a comparison is of one precision; fp32 everywhere (what every v2 run so far resolved to)
PRESETS["v2"] += " --precision fp32"


def preset(task: str, total_timesteps: int) -> str:
    """The shared flags of `task`'s studies and the run's length."""
    if task not in PRESETS:
        raise ValueError(f"no preset for task {task!r}; there are {', '.join(PRESETS)}")
    return f"{PRESETS[task]} --total-timesteps {total_timesteps}"
