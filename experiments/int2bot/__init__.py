"""The int2bot rig: its definition (``rig``) and its experiments."""
