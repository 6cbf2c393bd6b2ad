"""Which scenes there are: the bundled folders of real ALFRED/AI2-THOR kitchen data (envs/scenes/, FloorPlan1-25) and
those in the folder $MINITHOR_SCENES_DIR names. The pickup task (envs/thor.py) lists its kitchens from here on both
backends, and MiniThor loads a scene's files from the folder found here."""

import os
import re

SCENES_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "scenes")  # the bundled FloorPlan1-25
SCENES_DIR_VARIABLE = "MINITHOR_SCENES_DIR"  # a folder of more scene folders (its names hide bundled ones)
SCENE_FILES = ("layout.npy", "object-poses.json", "objects.json", "openable.json")  # what makes a scene folder


def scene_folders():
    """{scene name: its folder} of every folder holding SCENE_FILES, in $MINITHOR_SCENES_DIR and then in SCENES_DIR."""
    roots = [SCENES_DIR]
    if os.environ.get(SCENES_DIR_VARIABLE):
        roots.insert(0, os.environ[SCENES_DIR_VARIABLE])
    folders = {}
    for root in roots:
        for name in sorted(os.listdir(root)) if os.path.isdir(root) else []:
            folder = os.path.join(root, name)
            if name not in folders and all(os.path.isfile(os.path.join(folder, f)) for f in SCENE_FILES):
                folders[name] = folder
    return folders


def available_scenes():
    """The scene names, in natural order (FloorPlan2 before FloorPlan10)."""
    return sorted(scene_folders(), key=lambda name: [int(p) if p.isdigit() else p for p in re.split(r"(\d+)", name)])
