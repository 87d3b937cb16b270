"""The running_foot rig: its definition (``rig``) and its experiments."""
