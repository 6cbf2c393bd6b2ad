"""Chance and the ceiling on exactly the agents' evaluation episodes: a uniformly random policy and the oracle.

    python -m results.tools.reference_policies                                   # both, every scene, 100 episodes each
    python -m results.tools.reference_policies --policies oracle --scenes FloorPlan2 --episodes 20
    python -m results.tools.reference_policies --scenes FloorPlan5 --pickup-rule interaction-x10   # c under a rule

Episodes are the ones every agent's final evaluation plays: ThorPickupEnv(scene, **EVAL_ENV), the scripts' default
frame size, episode length and targets, reset with seeds 10**6 + k, k < --episodes (EVAL_SEED_OFFSET of the PPO
scripts). Each policy
and scene writes runs/<scene>__<policy>__<backend>__<seed>__<time>/eval.json with the keys of a training run's final
eval.json (exp_name "random" or "oracle", global_step 0), which `python -m results.tools.aggregate` collects beside the
agents. The reward is the scripts' default alpha * delta_d + beta * success - gamma_c * c (1, 10, 0.01), c under the
task's pickup rule (envs/episodes.py) or --pickup-rule's; with --pickup-rule the exp_name names the rule as the sweep
names an agent's variant ("random__pickup-rule_interaction-x10"), and the policies play the same episodes and actions
under every rule (the rule changes what they pay, not what they do).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np

import run_utils
from envs.episodes import PICKUP_RULES
from envs.oracle import oracle_actions
from envs.thor import ACTIONS, EVAL_LAYOUTS, ThorPickupEnv, resolve_backend, scene_list

EVAL_SEED_OFFSET = run_utils.EVAL_SEED_OFFSET  # the scripts' evaluation seeds (10**6 + k), read here by the tools

EVAL_ENV = dict(max_episode_steps=200)  # the scripts' default episode length; their render is the env's default


def eval_env_kwargs(task: str = "v2") -> dict:
    """ThorPickupEnv's keywords for the scripts' evaluation of `task`: v2 evaluates on the held-out layouts."""
    return dict(EVAL_ENV, task=task, layouts=EVAL_LAYOUTS[task])


ALPHA, BETA, GAMMA_C = 1.0, 10.0, 0.01  # the scripts' default reward weights


def step_reward(info) -> float:
    return ALPHA * info["delta_d"] + BETA * float(info["success"]) - GAMMA_C * info["c"]


def reference_actor(env, policy: str, rng, plan=None):
    """act() for run_utils.play_episode: "random" draws each action uniformly with rng; "oracle" follows
    oracle_actions(env), planned at each episode's first step (or `plan`, an iterator of its actions, for a caller
    that watches it), and draws uniformly once its plan has run out."""
    current = dict(actions=None)

    def act(obs, info, last_action, last_failed):
        if policy == "oracle" and last_action is None:  # a new episode: plan from its start
            current["actions"] = plan if plan is not None else oracle_actions(env)
        action = next(current["actions"], None) if current["actions"] is not None else None
        return int(rng.integers(len(ACTIONS))) if action is None else action

    return act


def play(env, policy: str, rng, actions=None) -> tuple[dict, float]:
    """One episode of `policy` in env (already reset) through the scripts' episode loop; returns (the env's episode
    stats, the return). `actions`: the oracle's plan (default: oracle_actions(env)), for a caller that watches it."""
    return run_utils.play_episode(env, None, {}, reference_actor(env, policy, rng, actions), step_reward)


def evaluate_policy(
    policy: str, scene: str, backend: str, num_episodes: int, seed: int = 0, task: str = "v2", **env_kwargs
) -> dict:
    """The scripts' evaluation (run_utils.evaluate: the same episodes, loop, metrics and per-episode records) of a
    reference policy; random's actions drawn from one generator seeded with seed."""
    env = ThorPickupEnv(scene=scene, backend=backend, **(eval_env_kwargs(task) | env_kwargs))
    result = run_utils.evaluate(
        env, reference_actor(env, policy, np.random.default_rng(seed)), num_episodes, step_reward
    )
    env.close()
    return result | dict(pickup_rule=env.pickup_rule)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--policies", nargs="+", default=["random", "oracle"], choices=["random", "oracle"])
    p.add_argument("--scenes", nargs="+", help="default: every scene of the backend (envs.thor.scene_list)")
    p.add_argument("--episodes", type=int, default=100, help="evaluation episodes per scene (seeds 10**6 + k)")
    p.add_argument("--backend", default="minithor", choices=["auto", "thor", "minithor"])
    p.add_argument("--seed", type=int, default=0, help="seed of the random policy's actions")
    p.add_argument(
        "--task", default="v2", choices=["v1", "v2"], help="the MiniThor task (v1: the committed v1 results')"
    )
    p.add_argument(
        "--pickup-rule", choices=list(PICKUP_RULES), help="how interactions count in c (default: the task's)"
    )
    p.add_argument("--runs-dir", default="runs")
    args = p.parse_args(argv)
    if args.episodes < 1:
        p.error(f"--episodes must be >= 1, got {args.episodes}")
    backend = resolve_backend(args.backend)
    for policy in args.policies:
        for scene in args.scenes or scene_list(backend):
            t0 = time.time()
            m = evaluate_policy(policy, scene, backend, args.episodes, args.seed, task=args.task,
                                pickup_rule=args.pickup_rule)  # fmt: skip
            exp_name = policy if args.pickup_rule is None else f"{policy}__pickup-rule_{args.pickup_rule}"
            m.update(
                global_step=0,
                scene=scene,
                backend=backend,
                task=args.task,
                seed=args.seed,
                exp_name=exp_name,
                final=True,
                eval_seconds=round(time.time() - t0, 1),
            )
            run_dir = os.path.join(args.runs_dir, f"{scene}__{exp_name}__{backend}__{args.seed}__{int(time.time())}")
            os.makedirs(run_dir, exist_ok=True)
            with open(os.path.join(run_dir, "eval.json"), "w") as f:
                json.dump(m, f, indent=2)
            nav = m["navigation_efficiency"]
            print(
                f"{exp_name:6s} {scene}: success {m['success_rate']:.1f}% of {m['episodes']}, return "
                f"{m['avg_cumulative_reward']:.2f}, nav eff {math.nan if nav is None else nav:.1f}, "
                f"{m['eval_seconds']:.0f} s -> {run_dir}/eval.json"
            )


if __name__ == "__main__":
    main()
