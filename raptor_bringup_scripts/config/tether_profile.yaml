# joy_script profile of the tether scenario: a steady move along the thesis direction at
# ~0.13 m/s, and the profile ends (deadman released: one released Joy -> one zero twist)
# while the arm is still moving, so that the stop after release is measured.
description: Tether scenario, released at 7 s while moving at full speed.
reference_model: {time_constant: 0.2, natural_frequency: 4.0, damping_ratio: 1.0}
duration: 7.0
segments:
  - start: 0.5
    end: 7.0
    linear: [-0.07, 0.10, 0.03]
