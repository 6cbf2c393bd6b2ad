"""MiniThor's GetInteractablePoses answers on disk, shared by every run on a machine (an SQLite file per view).

Why: a reset asks for the poses from which the target objects can be picked up, and MiniThor computes each answer by
rendering every candidate pose (~70-90 ms an object on a 2-core AMD EPYC, ~46 ms on an AMX Xeon). The answers depend
only on the scene's files, the object spawn, the object and the camera settings, so the process-wide cache in
minithor.controller._VIEW_CACHES fills once per run: ~800 (pose set, object) pairs per kitchen, about a minute,
front-loaded, paid again by every run. This file hands them to the next run instead.

Exactness: the file's name is a digest of everything an answer depends on: the scene's files, the view (scene,
width, height, fieldOfView, visibilityDistance), the source of every module of envs/minithor/ and of envs/raster.py
(which compute the answers), the Python, numpy and OpenCV versions and the CPU model (float rounding may differ
between CPU kinds), so that an edit of the renderer starts a new file; FORMAT covers the stored layout (pack,
unpack), so edits elsewhere in this file keep it. The poses are stored as float64 and rebuilt as the dicts MiniThor
returns (tests/test_minithor.py checks equality with computed answers).

Where: $MINITHOR_POSE_CACHE, else $THOR_PICKUP_CACHE (the directory perception's disk cache uses by default too; the
file names differ), else $XDG_CACHE_HOME/thor-pickup/minithor (~/.cache/thor-pickup/minithor).
MINITHOR_POSE_CACHE=off turns it off. A directory that cannot be written, or a locked or broken file, turns it off
with one warning: the answers are then computed, as without it. describe() says which of these happened.
"""

import hashlib
import os
import platform
import warnings
from pathlib import Path

import cv2
import numpy as np

from envs.disk_store import SqliteStore, cache_dir
from envs.machine import cpu_model

FORMAT = 1  # bump when the stored layout changes
VARIABLE = "MINITHOR_POSE_CACHE"
# what computes the answers: every module of MiniThor (envs/minithor/, in name order) and the raster kernels
_SOURCES = (*sorted(Path(__file__).with_name("minithor").glob("*.py")), Path(__file__).with_name("raster.py"))
_OPENED = []  # what open_store() did in this process, for describe(): PoseStore or the refusal's message


def store_dir():
    """The directory of the pose files, or None when MINITHOR_POSE_CACHE=off."""
    chosen = os.environ.get(VARIABLE)
    if chosen is not None:
        return None if chosen.strip().lower() in ("off", "0", "") else Path(chosen)
    return cache_dir("minithor")


def same_store_env() -> dict:
    """The environment variable that keeps a child process on this process's pose answers, even where the child gets a
    detection cache folder of its own (THOR_PICKUP_CACHE, which the answers otherwise fall back to): the speed
    harnesses' trainers all read one filled store."""
    return {VARIABLE: str(store_dir() or "off")}


def describe() -> str:
    """For the scripts' speed settings: where the answers are kept, or why they are not. Before any env has opened
    its file, the directory; afterwards, each file this process opened with its hits, or why it is not used."""
    directory = store_dir()
    if directory is None:
        return f"MiniThor pose answers not kept ({VARIABLE}=off)"
    if not _OPENED:
        return f"MiniThor pose answers in {directory}"
    return "; ".join(_state(opened) for opened in _OPENED)


def computed() -> int:
    """How many answers this process has looked up in its files and not found there (so computed), over all of them."""
    return sum(opened.lookups - opened.hits for opened in _OPENED if not isinstance(opened, str))


def _state(opened) -> str:
    if isinstance(opened, str):  # open_store() refused the file
        return opened
    if opened.store.failed:
        return f"MiniThor pose answers {opened.path}: off during the run ({opened.store.failed})"
    return f"MiniThor pose answers {opened.path}: {opened.hits} of {opened.lookups} lookups found"


def namespace(view, scene_folder, scene_files) -> dict:
    """Everything an answer depends on besides its key (pose set, object, rotations, horizons, positions)."""
    digest = hashlib.sha256()
    for path in [os.path.join(scene_folder, f) for f in scene_files] + [str(p) for p in _SOURCES]:
        with open(path, "rb") as f:
            digest.update(hashlib.sha256(f.read()).digest())
    return dict(format=FORMAT, view=list(view), files=digest.hexdigest(), python=platform.python_version(),
                numpy=np.__version__, opencv=cv2.__version__, cpu=cpu_model())  # fmt: skip


class PoseStore:
    """get(key) -> the poses list or None; put(key, poses). key: MiniThor's in-memory key (pose set, object index,
    rotations, horizons, positions), a tuple of ints, floats, tuples and None, stored as its repr()."""

    def __init__(self, directory, namespace: dict, timeout=120.0):
        self.hits = self.lookups = 0
        self.store = SqliteStore(
            directory, "minithor_poses", namespace, FORMAT, what="MiniThor's pose answers file",
            fix=f"or set {VARIABLE} to another directory, or to off",
            fallback="MiniThor computes them instead, with the same results", timeout=timeout,
        )  # fmt: skip
        self.path = self.store.path

    def get(self, key):
        self.lookups += 1
        found = self.store.get_many([repr(key).encode()])
        if not found:
            return None
        try:
            poses = unpack(next(iter(found.values())))
        except ValueError as e:  # a damaged entry
            self.store.off(e)
            return None
        self.hits += 1
        return poses

    def put(self, key, poses) -> None:
        self.store.put_many({repr(key).encode(): pack(poses)})


def open_store(view, scene_folder, scene_files):
    """The PoseStore of a view, or None: off, or a file that cannot be opened (then with a warning)."""
    directory = store_dir()
    if directory is None:
        return None
    try:
        store = PoseStore(directory, namespace(view, scene_folder, scene_files))
    except ValueError as e:
        _OPENED.append(f"MiniThor pose answers not kept: {e}")
        warnings.warn(f"{e}; MiniThor computes its pose answers instead")
        return None
    _OPENED.append(store)
    return store


# MiniThor's poses: dict(x, y, z, rotation, standing=True, horizon); y is the scene's agent height, kept as well
_FIELDS = ("x", "y", "z", "rotation", "horizon")


def pack(poses) -> bytes:
    if any(p["standing"] is not True or set(p) != {*_FIELDS, "standing"} for p in poses):
        raise ValueError("PoseStore keeps standing poses with the fields x, y, z, rotation, horizon only")
    return np.array([[p[k] for k in _FIELDS] for p in poses], dtype=np.float64).reshape(-1, len(_FIELDS)).tobytes()


def unpack(blob: bytes) -> list:
    rows = np.frombuffer(blob, dtype=np.float64).reshape(-1, len(_FIELDS))
    return [dict(x=float(x), y=float(y), z=float(z), rotation=float(r), standing=True, horizon=float(h))
            for x, y, z, r, h in rows]  # fmt: skip
