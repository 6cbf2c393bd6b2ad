"""How close is the PPO update to what this CPU can compute? A roofline check of the Nature CNN's minibatch step.

    python -m results.speed.benchmark_roofline                  # one thread, as the sweeps run
    python -m results.speed.benchmark_roofline --threads 2 --steps 64

It times, on this CPU:
- the practical peak: a 2048^3 fp32 matrix product (torch.mm), in GFLOP/s;
- one PPO minibatch step of the scripts' Agent (64 samples at the 64x64 policy input, forward, ppo_loss, backward,
  gradient clipping, Adam), built from ppo_baseline.py (3 input channels) and ppo_perception.py (its 3 perception
  channels: the same network, so the same figure), median of --steps steps;
- each of the three convolutions alone, forward and backward at the step's shapes, with its FLOPs.

The last lines give the bound: the step's time if every convolution ran at the matrix product's rate, everything else
unchanged. A speed-up the update cannot reach by faster kernels alone is a speed-up it must get from less compute
(a smaller network or input, fewer epochs or minibatches: the paper's hyperparameters fix those).
"""

from __future__ import annotations

import argparse
import time
import types

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import ppo_baseline
import run_utils
from envs import machine


def best_seconds(fn, repeats: int) -> float:
    fn()  # warm-up: oneDNN builds its kernels on the first call
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def matmul_gflops(n: int = 2048, repeats: int = 5) -> float:
    a, b = torch.randn(n, n), torch.randn(n, n)
    return 2 * n**3 / best_seconds(lambda: a @ b, repeats) / 1e9


def conv_layers(agent: nn.Module, x: torch.Tensor):
    """(conv module, its input shape, its output shape) for each Conv2d of agent.network, fed x."""
    layers = []
    for module in agent.network:
        if isinstance(module, nn.Conv2d):
            y = module(x)
            layers.append((module, tuple(x.shape), tuple(y.shape)))
            x = y
        else:
            x = module(x)
    return layers


def time_conv(conv: nn.Conv2d, in_shape, first: bool, repeats: int):
    """Forward and backward seconds of one convolution; the first layer's input needs no gradient (the frame)."""
    x = torch.randn(in_shape, requires_grad=not first)
    w = conv.weight.detach().clone().requires_grad_(True)
    b = conv.bias.detach().clone().requires_grad_(True)
    y = F.conv2d(x, w, b, stride=conv.stride)
    grad = torch.randn_like(y)

    def backward():
        F.conv2d(x, w, b, stride=conv.stride).backward(grad)

    forward_s = best_seconds(lambda: F.conv2d(x, w, b, stride=conv.stride), repeats)
    backward_s = best_seconds(backward, repeats) - forward_s  # backward() includes its own forward
    macs = int(np.prod(y.shape)) * conv.weight[0].numel()
    return forward_s, max(backward_s, 0.0), 2 * macs, 2 * macs * (1 if first else 2)


def minibatch_step_seconds(agent: nn.Module, channels: int, size: int, batch: int, steps: int) -> float:
    """Median seconds of the scripts' minibatch step on random data (ppo_baseline's update loop, args' defaults)."""
    g = torch.Generator().manual_seed(0)
    n = batch * 16
    obs = torch.randint(0, 256, (n, channels, size, size), dtype=torch.uint8, generator=g)
    target, action = torch.randint(0, 5, (n,), generator=g), torch.randint(0, 7, (n,), generator=g)
    old_logprob, advantages, returns, values = (torch.randn(n, generator=g) for _ in range(4))
    optimizer = torch.optim.Adam(agent.parameters(), lr=3e-4, eps=1e-5)
    times = []
    for k in range(steps + 2):  # two warm-up steps
        mb = torch.randint(0, n, (batch,), generator=g)
        t0 = time.perf_counter()
        _, newlogprob, entropy, newvalue = agent.get_action_and_value(obs[mb], target[mb], action[mb])
        pg_loss, v_loss, entropy_loss, *_ = ppo_baseline.ppo_loss(
            newlogprob, old_logprob[mb], advantages[mb], newvalue, values[mb], returns[mb], entropy, 0.2
        )
        loss = pg_loss - 0.01 * entropy_loss + 0.5 * v_loss
        optimizer.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_(agent.parameters(), 0.5)
        optimizer.step()
        if k >= 2:
            times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--steps", type=int, default=64, help="minibatch steps to time (one PPO update is 64)")
    p.add_argument("--repeats", type=int, default=20, help="repeats per convolution (the best is kept)")
    p.add_argument("--input-size", type=int, default=64, help="the policy input (the scripts' default)")
    p.add_argument("--minibatch-size", type=int, default=64)
    args = p.parse_args(argv)
    if min(args.threads, args.steps, args.repeats) < 1:
        p.error("--threads, --steps and --repeats must be >= 1")
    torch.set_num_threads(args.threads)
    allocator = run_utils.keep_freed_memory()  # as the scripts run
    print(
        f"CPU: {machine.describe_machine()}; torch {torch.__version__}, {torch.get_num_threads()} thread(s); {allocator}"
    )
    peak = matmul_gflops()
    print(f"practical peak: torch.mm 2048^3 fp32 at {peak:.1f} GFLOP/s")

    spaces = types.SimpleNamespace(
        single_observation_space=gym.spaces.Dict(target=gym.spaces.Discrete(5),
                                                 rgb=gym.spaces.Box(0, 255, (128, 128, 3), np.uint8)),
        single_action_space=gym.spaces.Discrete(7),
    )  # fmt: skip
    torch.manual_seed(0)
    agent = ppo_baseline.Agent(spaces, 3, args.input_size)  # ppo_perception's Agent is the same network on 3 channels
    channels, size, batch = 3, args.input_size, args.minibatch_size
    step_s = minibatch_step_seconds(agent, channels, size, batch, args.steps)
    print(f"minibatch step ({batch} x {channels}x{size}x{size}, forward + loss + backward + clip + Adam): "
          f"{1e3 * step_s:.2f} ms median of {args.steps}; one update (64 steps): {64 * step_s:.2f} s")  # fmt: skip

    conv_s = conv_at_peak_s = 0.0
    layers = conv_layers(agent, torch.zeros(batch, channels, size, size))
    for i, (conv, in_shape, out_shape) in enumerate(layers):
        fwd_s, bwd_s, fwd_flop, bwd_flop = time_conv(conv, in_shape, i == 0, args.repeats)
        conv_s += fwd_s + bwd_s
        conv_at_peak_s += (fwd_flop + bwd_flop) / (peak * 1e9)
        print(f"conv{i + 1} {in_shape} -> {out_shape}: forward {1e3 * fwd_s:.2f} ms "
              f"({fwd_flop / fwd_s / 1e9:.0f} GFLOP/s), backward {1e3 * bwd_s:.2f} ms "
              f"({bwd_flop / max(bwd_s, 1e-9) / 1e9:.0f} GFLOP/s)")  # fmt: skip
    print(f"convolutions: {1e3 * conv_s:.2f} ms of the step ({100 * conv_s / step_s:.0f} %); "
          f"at the peak rate {1e3 * conv_at_peak_s:.2f} ms")  # fmt: skip
    if conv_s > step_s:  # timed alone on a busy machine, they can take longer than the whole step took
        print("the convolutions alone took longer than the step (a busy machine?): the bound takes them as all of it")
        conv_s = step_s
    bound_s = step_s - conv_s + conv_at_peak_s
    print(f"bound: step_ms={1e3 * step_s:.2f} step_ms_if_convs_at_peak={1e3 * bound_s:.2f} "
          f"max_update_speedup={step_s / bound_s:.2f}")  # fmt: skip


if __name__ == "__main__":
    main()
