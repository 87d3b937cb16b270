"""The treadmill rig: its definition (``rig``) and its experiments."""
