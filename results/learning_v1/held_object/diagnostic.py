"""How much of its time a trained agent spends holding a wrong object (the evidence behind 866d52e).

Ran once, at 5527b0f (MiniThor still hid the held object), from the repository root, on the checkpoint of
runs/FloorPlan1__ppo_perception__detections_gt_masks_gt__minithor__1__1797314852 (the 200k-step gt-perception run):
`PYTHONPATH=. python results/learning_v1/held_object/diagnostic.py`. It printed, for 40 sampled evaluation episodes:
success 20, failed holding a wrong object 4, failed empty-handed 16; 243 wrong pickups and 239 drops; 21.4 % of the
steps spent holding a wrong object. At later commits the simulator draws the held object and the numbers differ.
"""
import sys, numpy as np, torch, importlib, gymnasium as gym
sys.argv = ["x"]
sys.path.insert(0, "/work/main")
ppo = importlib.import_module("ppo_perception")
from envs.thor import ThorPickupEnv, make_env
from perception.yolo_sam import Perception
ck = torch.load(sys.argv_ck if hasattr(sys, "argv_ck") else "runs/FloorPlan1__ppo_perception__detections_gt_masks_gt__minithor__1__1797314852/checkpoint.pt", map_location="cpu", weights_only=False)
a = ck["args"]
envs = gym.vector.SyncVectorEnv([make_env("FloorPlan1", "minithor", 1, 0, ground_truth=True)])
perc = Perception(tuple(a["targets"]), detections="gt", masks="gt")
agent = ppo.Agent(envs, perc.num_channels, 64, "bf16"); agent.load_state_dict(ck["model"]); agent.eval()
env = ThorPickupEnv(scene="FloorPlan1", backend="minithor", ground_truth=True)
g = torch.Generator().manual_seed(0)
stats = dict(success=0, fail_holding_wrong=0, fail_empty=0, held_steps=0, steps=0, drops=0, wrong_pickups=0)
N = 40
for k in range(N):
    obs, info = env.reset(seed=10**6 + k); done = False
    while not done:
        x = ppo.perceive(perc, obs["rgb"][None], [obs["target"]], [info["gt"]], 64, False)
        with torch.no_grad():
            logits = agent.actor(agent.hidden(x, torch.as_tensor([obs["target"]])))
        act = int(torch.multinomial(torch.softmax(logits, 1), 1, generator=g))
        held_before = bool(env.event.metadata["inventoryObjects"])
        obs, _, te, tr, info = env.step(act); done = te or tr
        held = env.event.metadata["inventoryObjects"]
        stats["steps"] += 1
        if held and not info["success"]: stats["held_steps"] += 1
        if act == 5 and not held_before and held and not info["success"]: stats["wrong_pickups"] += 1
        if act == 6 and held_before and not held: stats["drops"] += 1
    if info["success"]: stats["success"] += 1
    elif env.event.metadata["inventoryObjects"]: stats["fail_holding_wrong"] += 1
    else: stats["fail_empty"] += 1
print(N, "episodes:", stats, "share of steps holding a wrong object:", round(stats["held_steps"] / stats["steps"], 3))
