"""The paper's object-interaction task: find, approach and pick up a target object in an AI2-THOR kitchen.

One gymnasium environment drives both backends through the same `Controller`/`Event` API subset:
  - "thor":     ai2thor.controller.Controller (the Unity simulator; the paper's setting, needs a GPU/Vulkan or X),
  - "minithor": envs.minithor.Controller (the in-process stand-in built from real FloorPlan1-4 data),
  - "auto":     "thor" when AI2-THOR can start here, else "minithor", announced in one line.

The scripts compute the reward inline from the step info (`alpha * delta_d + beta * success - gamma_c * c`, c as the
task's pickup rule charges the step: envs/episodes.py), so the env returns 0.0 as its reward and puts every term in
`info`. See README.md for the task definition.
"""

from __future__ import annotations

import collections
import ctypes.util
import glob
import math
import os
import re
import sys

import gymnasium as gym
import numpy as np

from envs import catalog, episodes
from envs.episodes import EVAL_LAYOUTS  # noqa: F401  (the scripts' evaluation env reads it here)
from envs.masks import ground_truth

BACKENDS = ("auto", "thor", "minithor")
ACTIONS = ("MoveAhead", "RotateLeft", "RotateRight", "LookUp", "LookDown", "PickupObject", "DropHandObject")
DEFAULT_TARGETS = (
    "Mug", "Apple", "Knife", "Bread", "Book", "Fork", "CellPhone", "Pot", "Cup", "Egg", "Tomato", "Potato",
    "Spatula", "Spoon", "ButterKnife", "Kettle", "Plate", "Bowl", "Pan",
)  # fmt: skip
# iTHOR's pickupable object types (ai2thor documentation, "Object types"): what a target may be.
PICKUPABLE_TYPES = frozenset(DEFAULT_TARGETS) | {
    "AlarmClock", "AluminumFoil", "BaseballBat", "BasketBall", "Boots", "Bottle", "Candle", "Cloth", "CD",
    "CreditCard", "DishSponge", "Dumbbell", "Glassbottle", "HandTowel", "KeyChain", "Ladle", "Laptop", "Lettuce",
    "Newspaper", "Pen", "Pencil", "PepperShaker", "Pillow", "Plunger", "RemoteControl", "SaltShaker", "ScrubBrush",
    "SoapBar", "SoapBottle", "SprayBottle", "Statue", "TableTopDecor", "TeddyBear", "TennisRacket", "TissueBox",
    "ToiletPaper", "Towel", "Vase", "Watch", "WateringCan", "WineBottle",
}  # fmt: skip
# The paper's THOR settings (shared by both backends so that the task is the same).
THOR_SETTINGS = dict(gridSize=0.25, rotateStepDegrees=90, visibilityDistance=1.5, fieldOfView=90)
HORIZONS = (-30, 0, 30, 60)  # LookUp/LookDown move 30 degrees within [-30, 60]
START_HORIZON = 0
# v2's RandomizeLighting arguments (AI2-THOR's names): brightness and colour per light, as AI2-THOR's examples use
# them, with the colour's saturation kept low so a light tints the kitchen rather than floods it with one hue
LIGHTING = dict(brightness=(0.6, 1.4), randomizeColor=True, hue=(0.0, 1.0), saturation=(0.0, 0.3), synchronized=False)
ITHOR_KITCHEN = re.compile(r"^FloorPlan([1-9]|[12][0-9]|30)(_physics)?$")  # iTHOR kitchens are FloorPlan1..30
# The kitchen splits (issue 29): FloorPlan21-25 are never trained or tuned on, by agents or by the detector;
# FloorPlan1-20 are for training; FloorPlan1-4 are the paper's kitchens (Table I).
SCENE_SPLITS = {
    "train": tuple(f"FloorPlan{n}" for n in range(1, 21)),
    "test": tuple(f"FloorPlan{n}" for n in range(21, 26)),
    "paper": tuple(f"FloorPlan{n}" for n in range(1, 5)),
}


class BackendUnavailable(RuntimeError):
    """`--backend thor` was asked for but AI2-THOR cannot start on this machine."""


# ---------------------------------------------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------------------------------------------
def thor_unavailable_reason() -> str | None:
    """Why AI2-THOR cannot start here, or None when it can. Checked before launching Unity, because ai2thor 5.0.0
    either raises at once (no build) or hangs forever opening its FIFO when the renderer cannot start."""
    try:
        import ai2thor.build
        import ai2thor.controller  # noqa: F401
    except Exception as e:  # ImportError, or Xlib missing, ...
        return f"the ai2thor package does not import ({e}); pip install ai2thor"
    platform = thor_platform_name()
    if platform is None:
        return (
            "no renderer: neither Vulkan (libvulkan1 + a GPU driver ICD, for ai2thor.platform.CloudRendering) "
            "nor an X display (DISPLAY) is available"
        )
    build_dir = os.path.expanduser(f"~/.ai2thor/releases/thor-{platform}-{ai2thor.build.COMMIT_ID}")
    if not os.path.isdir(build_dir):
        return (
            f"the AI2-THOR Unity build is not downloaded ({build_dir} is missing); download it once online with "
            "`python -m envs.thor --download-thor`"
        )
    return None


def thor_platform_name() -> str | None:
    """'CloudRendering' when Vulkan with a GPU driver is present, 'Linux64' when an X display is, else None."""
    has_icd = any(glob.glob(p) for p in ("/usr/share/vulkan/icd.d/*.json", "/etc/vulkan/icd.d/*.json"))
    if ctypes.util.find_library("vulkan") is not None and has_icd:
        return "CloudRendering"
    if sys.platform == "darwin":
        return "OSXIntel64"
    if os.environ.get("DISPLAY"):
        return "Linux64"
    return None


def resolve_backend(backend: str) -> str:
    """Map 'auto' | 'thor' | 'minithor' to the backend that will run; 'thor' fails loudly, never falls back."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}")
    if backend == "minithor":
        return "minithor"
    reason = thor_unavailable_reason()
    if backend == "thor":
        if reason is not None:
            raise BackendUnavailable(f"--backend thor: AI2-THOR cannot start here: {reason}. Use --backend minithor.")
        return "thor"
    if reason is None:
        print("backend auto -> thor (AI2-THOR can start here)", file=sys.stderr)
        return "thor"
    print(f"backend auto -> minithor (AI2-THOR cannot start here: {reason})", file=sys.stderr)
    return "minithor"


def scene_list(backend: str) -> list[str]:
    """The scenes that `scene="all"` draws from: MiniThor's scene folders (envs/scenes/ and $MINITHOR_SCENES_DIR,
    see envs/catalog.py), on the thor backend those of them that are iTHOR kitchens (the bundled FloorPlan1-25)."""
    scenes = catalog.available_scenes()
    return [s for s in scenes if ITHOR_KITCHEN.match(s)] if backend == "thor" else scenes


def resolve_scenes(scene: str, backend: str) -> list[str]:
    """The kitchens an env draws its episodes from: a scene name, a split of SCENE_SPLITS (train, test, paper),
    'all' (scene_list), or a comma list of those (in order, each once). On the thor backend any iTHOR kitchen
    (FloorPlan1..30) is a name too; on 'auto' what either backend accepts. A bad name raises one line naming the
    valid choices."""
    backends = ("thor", "minithor") if backend == "auto" else (backend,)
    resolved = []
    for name in (part.strip() for part in scene.split(",")):
        if name == "all":
            names = scene_list("minithor" if "minithor" in backends else "thor")
        elif name in SCENE_SPLITS:
            names = list(SCENE_SPLITS[name])
        else:
            names = [name]
        for s in names:
            if not any(s in scene_list(b) or (b == "thor" and ITHOR_KITCHEN.match(s)) for b in backends):
                extra = (
                    "" if backend == "minithor" else " (or any iTHOR kitchen FloorPlan1..FloorPlan30 on --backend thor)"
                )
                listed = ", ".join(scene_list("thor" if backend == "thor" else "minithor"))
                raise ValueError(
                    f"unknown scene {s!r}; valid scenes: {listed}, all, a split ({', '.join(SCENE_SPLITS)}), "
                    f"or a comma list of these{extra}"
                )
            if s not in resolved:
                resolved.append(s)
    return resolved


def check_scene(scene: str, backend: str) -> None:
    """Raise ValueError (one line naming the valid choices) unless resolve_scenes accepts scene on backend."""
    resolve_scenes(scene, backend)


def check_targets(targets) -> None:
    unknown = [t for t in targets if t not in PICKUPABLE_TYPES]
    if unknown or not targets:
        raise ValueError(
            f"unknown target type(s) {unknown or targets!r}; valid target types: {', '.join(sorted(PICKUPABLE_TYPES))}"
        )


def start_controller(
    backend: str,
    scene: str,
    width: int,
    height: int,
    ground_truth: bool,
    timeout_s: float,
    task: str = episodes.DEFAULT_TASK,
):
    """Start the simulator with the paper's settings. Both backends take the same arguments; MiniThor also takes
    the task version, which sets its look (v2: shapes, textures and AI2-THOR's material and lighting actions)."""
    settings = dict(
        scene=scene,
        width=width,
        height=height,
        renderInstanceSegmentation=ground_truth,
        renderDepthImage=False,
        **THOR_SETTINGS,
    )
    if backend == "minithor":
        from envs import minithor

        return minithor.Controller(minithorVersion=task, **settings)
    import ai2thor.controller
    import ai2thor.platform
    import ai2thor.wsgi_server

    # The platform must be a class: ai2thor 5.0.0 crashes on the string form. The Wsgi server honours
    # server_start_timeout and server_timeout; the FIFO server can hang forever when Unity dies.
    platform = getattr(ai2thor.platform, thor_platform_name() or "CloudRendering")
    return ai2thor.controller.Controller(
        platform=platform,
        server_class=ai2thor.wsgi_server.WsgiServer,
        server_timeout=timeout_s,
        server_start_timeout=max(timeout_s, 300.0),
        snapToGrid=True,
        **settings,
    )


# ---------------------------------------------------------------------------------------------------------------
# Geometry on the reachable grid
# ---------------------------------------------------------------------------------------------------------------
def grid_cell(position: dict, grid_size: float) -> tuple[int, int]:
    return round(position["x"] / grid_size), round(position["z"] / grid_size)


def geodesic_distances(cells: set, goals: set) -> dict:
    """Breadth-first distance (in grid steps) from every reachable cell to the nearest goal cell, 4-connected."""
    dist = {g: 0 for g in goals if g in cells}
    queue = collections.deque(dist)
    while queue:
        x, z = queue.popleft()
        for n in ((x + 1, z), (x - 1, z), (x, z + 1), (x, z - 1)):
            if n in cells and n not in dist:
                dist[n] = dist[(x, z)] + 1
                queue.append(n)
    return dist


def navigation_efficiency(success: bool, optimal_path_length: float, path_length: float) -> float:
    """optimal / actual path length x 100, capped at 100; defined on successful episodes only (nan otherwise)."""
    if not success:
        return math.nan
    if path_length <= 0.0:
        return 100.0
    return min(100.0, 100.0 * optimal_path_length / path_length)


# ---------------------------------------------------------------------------------------------------------------
# The environment
# ---------------------------------------------------------------------------------------------------------------
class ThorPickupEnv(gym.Env):
    """Find, approach and pick up the episode's target object type. Discrete(7) actions, see ACTIONS.

    obs = {"rgb": (H, W, 3) uint8, "target": index into `targets`}. The step reward is 0.0: the scripts compute
    `alpha * delta_d + beta * success - gamma_c * c` from info: info["c"] is the step's c under `pickup_rule`,
    info["collision"] whether the action failed, info["wrong_pickup"] whether it took another object than the target.
    Terminated on success, truncated at `max_episode_steps` (or when the simulator had to be restarted). render_mode
    "rgb_array": render() returns the frame (it is also the observation's "rgb"); None: render() returns None.
    Registered with gymnasium as "ThorPickup-v0" (envs/__init__.py).

    The episode options (envs/episodes.py): `task` "v2" (default) or "v1" (the committed results' task, its frames,
    starts and layouts bit for bit); `layouts` "train" | "eval" | "all" (default: v2 "train", v1 "all"), the object
    layouts an episode may use, disjoint between "train" and "eval"; `min_start_steps` (default: v2 4, v1 0), the
    fewest grid steps from the start to every pose that can pick the target up; `pickup_rule` (default: the task's,
    episodes.DEFAULT_PICKUP_RULE) one of episodes.PICKUP_RULES, how PickupObject and DropHandObject count in c; `scene`
    a kitchen, a comma list, a split of SCENE_SPLITS or "all" (resolve_scenes); `width`, `height` the frame (default:
    the task's render size, episodes.RENDER_SIZES: v2 256, v1 128).
    """

    # render_fps: the frame rate of the evaluation videos (the simulators have no clock of their own)
    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scene: str = "FloorPlan1",
        backend: str = "minithor",
        width: int | None = None,
        height: int | None = None,
        max_episode_steps: int = 200,
        targets=DEFAULT_TARGETS,
        ground_truth: bool = False,
        timeout_s: float = 60.0,
        max_restarts: int = 10,
        render_mode: str | None = None,
        task: str = episodes.DEFAULT_TASK,
        layouts: str | None = None,
        min_start_steps: int | None = None,
        pickup_rule: str | None = None,
    ):
        if backend not in ("thor", "minithor"):
            raise ValueError(f"backend must be resolved first (thor or minithor), got {backend!r}; see resolve_backend")
        self.scenes = resolve_scenes(scene, backend)  # what reset() draws from (checks the names)
        check_targets(tuple(targets))
        episodes.check_task(task, layouts, min_start_steps, pickup_rule)
        width = episodes.RENDER_SIZES[task] if width is None else width  # the task's render size
        height = episodes.RENDER_SIZES[task] if height is None else height
        if width < 16 or height < 16:
            raise ValueError(f"frame size {width}x{height} is too small; use at least 16x16 (e.g. 128x128)")
        if max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {max_episode_steps}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.scene, self.backend, self.width, self.height = scene, backend, width, height
        self.max_episode_steps, self.targets, self.with_gt = max_episode_steps, tuple(targets), ground_truth
        self.task = task
        self.layouts = episodes.DEFAULT_LAYOUTS[task] if layouts is None else layouts
        self.min_start_steps = episodes.DEFAULT_MIN_START_STEPS[task] if min_start_steps is None else min_start_steps
        self.pickup_rule = episodes.DEFAULT_PICKUP_RULE[task] if pickup_rule is None else pickup_rule
        self.timeout_s, self.max_restarts, self.restarts = timeout_s, max_restarts, 0
        self.grid_size = THOR_SETTINGS["gridSize"]
        self.observation_space = gym.spaces.Dict(
            rgb=gym.spaces.Box(0, 255, (height, width, 3), np.uint8), target=gym.spaces.Discrete(len(self.targets))
        )
        self.action_space = gym.spaces.Discrete(len(ACTIONS))
        self.render_mode = render_mode
        self.controller = None
        self.event = None

    # -- simulator calls, all through one place so that a crash or a time-out can be survived ---------------------
    def _start(self, scene: str):
        self.controller = start_controller(
            self.backend, scene, self.width, self.height, self.with_gt, self.timeout_s, self.task
        )

    def _restart(self, error: Exception):
        self.restarts += 1
        print(
            f"ThorPickupEnv: simulator failed ({type(error).__name__}: {error}); restart {self.restarts}",
            file=sys.stderr,
        )
        if self.restarts > self.max_restarts:
            raise RuntimeError(f"the simulator failed {self.restarts} times; giving up") from error
        try:
            self.controller.stop()
        except Exception:
            pass  # it is already dead
        self.controller = None

    def _step(self, **action):
        self.event = self.controller.step(**action)
        return self.event

    # -- episodes -------------------------------------------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        while True:
            try:
                return self._new_episode()
            except (ValueError, BackendUnavailable):
                raise
            except Exception as e:  # Unity died or timed out: start a new one and a fresh episode
                self._restart(e)

    def _new_episode(self):
        """Load the scene, re-place its objects, then sample the target and the start pose (AllenAct's task-sampler
        split: sampling here, stepping in step())."""
        rng = self.np_random
        scene = self.scenes[rng.integers(len(self.scenes))] if len(self.scenes) > 1 else self.scenes[0]
        if self.controller is None:
            self._start(scene)
        else:  # a reset clears what the last episode moved or held (and, on AI2-THOR, the materials)
            self.event = self.controller.reset(scene=scene)
        self._spawn(episodes.spawn_seed(self.layouts, rng))
        if self.task == "v2":
            self._randomize_appearance()
        reachable = self._step(action="GetReachablePositions").metadata["actionReturn"]
        self.cells = {grid_cell(p, self.grid_size) for p in reachable}
        self.target_type, self.steps_to_goal = self._sample_target(scene, rng)
        self.start_steps = self._sample_start_pose(rng, agent_y=reachable[0]["y"])
        self.scene_name = scene
        self.steps = 0
        self.distance_m = self._distance_m()
        self.optimal_path_length = self.distance_m
        self.path_length = 0.0
        self.attempts = 0
        self.wrong_pickups = 0
        self.collisions = 0
        self.invalid_cost = 0.0  # the episode's sum of c
        self.success = False
        return self._obs(), self._info()

    def _sample_target(self, scene: str, rng) -> tuple[str, dict]:
        """A target type present in the scene out of `targets` with at least one pose it can be picked from and a
        cell at least min_start_steps from every such pose, and steps_to_goal: {reachable cell: grid steps to the
        nearest such pose} (cells that cannot reach one left out). Where no type has a cell that far (a small
        kitchen), the type whose farthest cell is farthest."""
        by_type = collections.defaultdict(list)
        for o in self.event.metadata["objects"]:
            if o["pickupable"] and o["objectType"] in self.targets:
                by_type[o["objectType"]].append(o)
        candidates = sorted(by_type)
        rng.shuffle(candidates)
        reachable = []
        for target_type in candidates:
            goals = set()
            for o in by_type[target_type]:
                goals |= {grid_cell(p, self.grid_size) for p in self._interactable_poses(o["objectId"])}
            steps_to_goal = geodesic_distances(self.cells, goals)
            if steps_to_goal and max(steps_to_goal.values()) >= self.min_start_steps:
                return target_type, steps_to_goal
            if steps_to_goal:
                reachable.append((max(steps_to_goal.values()), target_type, steps_to_goal))
        if reachable:
            _, target_type, steps_to_goal = max(reachable, key=lambda r: r[0])  # the first of the farthest
            return target_type, steps_to_goal
        raise ValueError(
            f"{scene}: none of the target types {self.targets} is present and reachable; present pickupable "
            f"types: {sorted({o['objectType'] for o in self.event.metadata['objects'] if o['pickupable']})}"
        )

    def _spawn(self, seed: int) -> None:
        """Re-place the scene's objects. THOR's InitialRandomSpawn changes their objectIds: read ids only after it."""
        self._step(action="InitialRandomSpawn", randomSeed=seed, forceVisible=True, numPlacementAttempts=5,
                   placeStationary=True)  # fmt: skip

    def _interactable_poses(self, object_id: str) -> list:
        """The standing poses (on the grid, at the task's horizons) from which object_id can be picked up."""
        event = self._step(action="GetInteractablePoses", objectId=object_id, horizons=list(HORIZONS), standings=[True])
        return event.metadata["actionReturn"] or []

    def _randomize_appearance(self) -> None:
        """v2's domain randomization, the same actions on both backends: AI2-THOR's own RandomizeMaterials (each
        object a material of its kind) and RandomizeLighting (brightness and light colour per light)."""
        self._step(action="RandomizeMaterials")
        self._step(action="RandomizeLighting", **LIGHTING)

    def _sample_start_pose(self, rng, agent_y: float) -> int:
        """Teleport the agent to a random start cell (episodes.start_cells: at least min_start_steps grid steps
        from where the target can be picked up), a random heading, horizon 0; return its steps to the target."""
        start_cells = episodes.start_cells(self.steps_to_goal, self.min_start_steps)
        x, z = start_cells[rng.integers(len(start_cells))]
        self._step(
            action="TeleportFull",
            x=x * self.grid_size,
            y=agent_y,
            z=z * self.grid_size,
            rotation=dict(x=0, y=90 * int(rng.integers(4)), z=0),
            horizon=START_HORIZON,
            standing=True,
        )
        if not self.event.metadata["lastActionSuccess"]:
            raise RuntimeError(f"TeleportFull to a reachable cell failed: {self.event.metadata['errorMessage']}")
        return self.steps_to_goal[x, z]

    def _distance_m(self) -> float:
        """Geodesic distance (metres) from the agent to the nearest pose from which the target can be picked."""
        cell = grid_cell(self.event.metadata["agent"]["position"], self.grid_size)
        return self.steps_to_goal.get(cell, max(self.steps_to_goal.values()) + 1) * self.grid_size

    def step(self, action):
        name = ACTIONS[int(action)]
        try:
            collision = not self._act(name)
        except Exception as e:  # Unity died or timed out: end this episode; the next reset starts a fresh one
            self._restart(e)
            self.steps += 1
            info = self._info(delta_d=0.0, collision=False)  # and c = 0: the simulator failed, not the agent
            info["episode"] = self._episode_stats()
            return self._last_obs, 0.0, False, True, info
        self.steps += 1
        self.collisions += collision
        self.attempts += name == "PickupObject"
        held = self.event.metadata["inventoryObjects"]
        self.success = any(o["objectType"] == self.target_type for o in held)
        # a pickup that took another object than the target: no failed action, but a drop to undo; the rule prices it
        wrong_pickup = name == "PickupObject" and not collision and not self.success
        self.wrong_pickups += wrong_pickup
        c = episodes.action_cost(self.pickup_rule, name, collision, wrong_pickup)
        self.invalid_cost += c
        distance_m = self._distance_m()
        delta_d, self.distance_m = self.distance_m - distance_m, distance_m
        terminated = self.success
        truncated = not terminated and self.steps >= self.max_episode_steps
        info = self._info(delta_d=delta_d, collision=collision, c=c, wrong_pickup=wrong_pickup)
        if terminated or truncated:
            info["episode"] = self._episode_stats()
        return self._obs(), 0.0, terminated, truncated, info

    def _act(self, name: str) -> bool:
        """Run one action; return whether it succeeded (a failure is info["collision"], and counts in c)."""
        meta = self.event.metadata
        if name == "PickupObject":
            if meta["inventoryObjects"]:
                return False  # the hand is full: drop first, as AI2-THOR's PickupObject requires
            visible = [o for o in meta["objects"] if o["visible"] and o["pickupable"] and not o["isPickedUp"]]
            if not visible:
                return False
            nearest = min(visible, key=lambda o: o["distance"])
            return self._step(action="PickupObject", objectId=nearest["objectId"]).metadata["lastActionSuccess"]
        if name in ("LookUp", "LookDown"):
            horizon = meta["agent"]["cameraHorizon"] + (-30 if name == "LookUp" else 30)
            if not HORIZONS[0] - 1e-3 <= horizon <= HORIZONS[-1] + 1e-3:
                return False  # past the horizon limit; THOR builds differ in whether they clamp or fail
            return self._step(action=name, degrees=30).metadata["lastActionSuccess"]
        before = meta["agent"]["position"]
        ok = self._step(action=name).metadata["lastActionSuccess"]
        if ok and name == "MoveAhead":
            after = self.event.metadata["agent"]["position"]
            self.path_length += math.hypot(after["x"] - before["x"], after["z"] - before["z"])
        return ok

    def _obs(self):
        self._last_obs = {"rgb": self.event.frame.copy(), "target": self.targets.index(self.target_type)}
        return self._last_obs

    def _info(self, delta_d: float = 0.0, collision: bool = False, c: float = 0.0, wrong_pickup: bool = False) -> dict:
        info = dict(
            delta_d=float(delta_d),
            success=bool(self.success),
            collision=bool(collision),
            c=float(c),
            wrong_pickup=bool(wrong_pickup),
            target_type=self.target_type,
            scene=self.scene_name,
            backend=self.backend,
        )
        if self.with_gt:
            objects = {o["objectId"]: o for o in self.event.metadata["objects"]}
            info["gt"] = ground_truth(self.event, objects)
        return info

    def _episode_stats(self) -> dict:
        return dict(
            success=bool(self.success),
            length=self.steps,
            path_length=self.path_length,
            optimal_path_length=self.optimal_path_length,
            navigation_efficiency=navigation_efficiency(self.success, self.optimal_path_length, self.path_length),
            interaction_attempts=self.attempts,
            wrong_pickups=self.wrong_pickups,
            collisions=self.collisions,
            invalid_cost=self.invalid_cost,
            target_type=self.target_type,
            scene=self.scene_name,
            backend=self.backend,
            restarts=self.restarts,
            start_steps=self.start_steps,
            task=self.task,
            pickup_rule=self.pickup_rule,
        )

    def render(self):
        if self.render_mode != "rgb_array" or self.event is None:
            return None
        return self.event.frame.copy()

    def close(self):
        if self.controller is not None:
            try:
                self.controller.stop()
            finally:
                self.controller = None


def make_env(
    scene: str,
    backend: str,
    seed: int,
    idx: int,
    task: str = episodes.DEFAULT_TASK,
    layouts: str | None = None,
    pickup_rule: str | None = None,
    **env_kwargs,
):
    """Thunk for gymnasium.vector.SyncVectorEnv, as in CleanRL (`backend` must be resolved already). task: "v2"
    (default) or "v1" (the committed results' task); layouts: "train" (v2's default), "eval" (the evaluation env's)
    or "all" (v1's default); pickup_rule: how c charges interactions (episodes.PICKUP_RULES; None: the task's);
    scene: a name, a comma list, a split (train, test, paper) or all."""

    def thunk():
        env = ThorPickupEnv(
            scene=scene, backend=backend, task=task, layouts=layouts, pickup_rule=pickup_rule, **env_kwargs
        )
        env.action_space.seed(seed + idx)
        return env

    return thunk


def download_thor() -> None:
    """Download the Unity build once (online), for the renderer this machine has."""
    import ai2thor.controller
    import ai2thor.platform

    platform = getattr(ai2thor.platform, thor_platform_name() or "CloudRendering")
    ai2thor.controller.Controller(platform=platform, download_only=True)
    print(f"AI2-THOR build for {platform.__name__} is in ~/.ai2thor/releases")


if __name__ == "__main__":
    if "--download-thor" in sys.argv:
        download_thor()
    else:
        reason = thor_unavailable_reason()
        print("AI2-THOR can start here" if reason is None else f"AI2-THOR cannot start here: {reason}")
