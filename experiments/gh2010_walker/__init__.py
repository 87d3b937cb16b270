"""The gh2010_walker rig: its definition (``rig``) and its experiments."""
