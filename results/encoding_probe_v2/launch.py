"""What must perception carry for the policy to learn? (issue 36, item 2). The perception agent with ground-truth
boxes and masks (--detections gt --masks gt: the ceiling of any detector) under each encoding of perception/encoding.py,
on FloorPlan5, a training kitchen in neither table (Table I's FloorPlan1-4, the test split's FloorPlan21-25): seeds 1
and 2, 204,800 steps, evaluated every 25k steps on v2's held-out layouts and at the end on 100 episodes. The RGB
baseline, random and the oracle on those same episodes come from results/pickup_rule_v2 (same kitchen, steps, seeds,
rule and episodes: its ppo_baseline__pickup-rule_lenient runs).

    python -m results.encoding_probe_v2.launch                # print the commands
    python -m results.encoding_probe_v2.launch --run          # run them, 2 at a time; rerun to resume
    python -m results.encoding_probe_v2.table                 # the table (note.md quotes it)

The encodings go first, seed by seed, and within a seed the most telling pair first (today's encoding against the
semantic one), so that a study cut short still compares encodings on the same seeds. Then the policy's input size (96
and 128 against 64) with the semantic encoding beside the baseline at those sizes, then both agents at 64 px again
with the flag spelled out (the encodings' 64 px runs ran on the AVX-512 EPYC, the sizes on the one without, and runs
of two CPUs are not compared), then the RGB-beside-perception ablation. Last, what the detector's errors cost (item
7): the same agent with v2's own YOLO and SAM (its defaults, the committed candidates; each run records their
SHA-256), against the same encoding with ground truth.
"""

import sys

from results.tools.presets import preset
from results.tools.sweep import launch, sweep_commands, variant_name

SCENE = "FloorPlan5"
SEEDS = (1, 2)
FINAL_EPISODES = 100
EXTRA = preset("v2", 204_800)  # results/tools/presets.py: 100 final episodes (FINAL_EPISODES), evaluations every 25k
GT = "--detections gt --masks gt"
ENCODINGS = ("targets", "semantic", "vocabulary", "semantic+outlines")  # the order a seed's runs go in
SIZES = (96, 128)  # the policy's input side beside the default 64, with SIZE_ENCODING
SIZE_ENCODING = "semantic"
# the 64 px pair again, flag spelled out, on the CPU the sizes ran on: the encodings' 64 px runs ran on another
CONTROL_SIZE = 64
# steps per second per worker, two workers on the 2-core AMD EPYC, evaluations included (LOG.md's wall_s): the first
# two runs here (1437 and 1668 s) and results/pickup_rule_v2's baseline runs (1499-1826 s), for the estimate
SPS = {
    "ppo_perception": (125, "encoding_probe_v2 seed 1, eec749c"),
    "ppo_baseline": (115, "pickup_rule_v2, 2097847"),
    # YOLO + SAM: 59.7-61.9 alone on quiet cores (results/speed/peers_1b4e4d7), less for two side by side
    "ppo_perception__encoding_semantic": (30, "its own runs, LOG.md: 29-34 SPS beside a detector training"),
}


def phases():
    """The run sets, (agent, flags) each, in five phases: the encodings, the input sizes, their 64 px control, the
    RGB ablation, the detector's errors."""
    encodings = [("ppo_perception", f"{GT} --encoding {e}") for e in ENCODINGS]
    sizes = []
    for size in SIZES:
        sizes.append(("ppo_perception", f"{GT} --encoding {SIZE_ENCODING} --policy-input-size {size}"))
        sizes.append(("ppo_baseline", f"--policy-input-size {size}"))
    control = [("ppo_perception", f"{GT} --encoding {SIZE_ENCODING} --policy-input-size {CONTROL_SIZE}"),
               ("ppo_baseline", f"--policy-input-size {CONTROL_SIZE}")]  # fmt: skip
    rgb = [("ppo_perception", f"{GT} --encoding {SIZE_ENCODING} --obs rgb+percept")]
    detector = [("ppo_perception", f"--encoding {SIZE_ENCODING}")]  # YOLO + SAM: the task's default weights
    return encodings, sizes, control, rgb, detector


def commands(python="python"):
    """Phase by phase, and within a phase seed by seed."""
    runs = []
    for phase in phases():
        for seed in SEEDS:
            for agent, flags in phase:
                extra = f"{flags} --exp-name {variant_name(agent, flags)} {EXTRA}"
                runs += sweep_commands([agent], [SCENE], [seed], (), extra, python)
    return runs


if __name__ == "__main__":
    sys.exit(launch(commands(), "results/encoding_probe_v2/LOG.md", sys.argv, SPS))
