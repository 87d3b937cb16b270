"""MJCF models shipped with leg_testbench, one folder per rig (Menagerie style)."""

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
