"""Environments: the AI2-THOR pickup task (thor.py) and MiniThor, its in-process stand-in (minithor.py)."""
