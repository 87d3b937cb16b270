"""The indego_leg rig: its definition (``rig``) and its experiments."""
