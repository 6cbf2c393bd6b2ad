"""Environments: the AI2-THOR pickup task (thor.py) and MiniThor, its in-process stand-in (minithor/).

`import envs` registers the task with gymnasium, by name only (the simulators load when an env is made):
    gymnasium.make("ThorPickup-v0", scene="FloorPlan1", backend="minithor")
"""

import gymnasium

if "ThorPickup-v0" not in gymnasium.registry:
    gymnasium.register(id="ThorPickup-v0", entry_point="envs.thor:ThorPickupEnv")
