"""leg_testbench: a MuJoCo testbench for lower-limb robots and assistive devices."""

__version__ = "0.1.0"
