"""Test setup: the scripts are imported as modules (their maths are top-level functions) from the repo root."""

import importlib
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# ppo_perception.py is a fork of ppo_baseline.py with the same maths: the same hand-computed cases check both.
PPO_SCRIPTS = [name for name in ("ppo_baseline", "ppo_perception") if (ROOT / f"{name}.py").exists()]


@pytest.fixture(params=PPO_SCRIPTS)
def ppo(request):
    """Each PPO script that exists, imported as a module."""
    return importlib.import_module(request.param)
