"""The coman rig: its definition (``rig``) and its experiments."""
