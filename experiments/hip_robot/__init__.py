"""The hip_robot rig: its definition (``rig``) and its experiments."""
