"""Test setup: the scripts are imported as modules (their maths are top-level functions) from the repo root."""

import atexit
import importlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# ppo_perception's disk cache of detections: a fresh one for this session (and its subprocesses), never the user's
os.environ["THOR_PICKUP_CACHE"] = tempfile.mkdtemp(prefix="pytest_thor_pickup_cache_")
atexit.register(shutil.rmtree, os.environ["THOR_PICKUP_CACHE"], ignore_errors=True)

# every ppo_*.py at the root, a fork included: they share the maths, so the same hand-computed cases check each
PPO_SCRIPTS = sorted(path.stem for path in ROOT.glob("ppo_*.py"))


@pytest.fixture(params=PPO_SCRIPTS)
def ppo(request):
    """Each PPO script that exists, imported as a module."""
    return importlib.import_module(request.param)
