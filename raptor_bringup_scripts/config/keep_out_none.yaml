# No keep-out volumes: dls_ik then keeps only the arm's own links apart. The tether scenario and the
# latency benchmark use it, because their start pose (tether_scenario.START_CONFIGURATION, the
# shoulder lowered) puts the arm inside the default vehicle of raptor_description/config/keep_out.yaml.
keep_out: []
