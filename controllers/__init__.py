"""Control laws, one module per law. Pure: no file I/O, no plotting, no MuJoCo data access."""

# name -> (module, one-line description); `leg-testbench list` shows these.
CONTROLLERS = {
    "computed_torque": ("controllers.computed_torque", "computed-torque control with PD feedback (seed 003 eq. 2)"),
    "friction_compensation": ("controllers.friction_compensation",
                              "fuzzy-membership Coulomb/viscous friction compensation (seed 003 Fig. 4)"),
    "int2bot_model": ("controllers.int2bot_model", "Int²Bot analytic dynamics M, C, G (seed 003 eq. 1, Table II)"),
}
