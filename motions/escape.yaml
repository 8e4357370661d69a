# Low Dominance, avoidance (the paper's Table I and Fig. 3). Offsets from neutral.
name: escape
kind: avoidance
description: >-
  Escape: the arm withdraws from the hand, leaning back away from the sensor side while
  turning aside and lifting its wrist out of reach, cowers there for a moment, then
  comes back. Higher dislike makes the retreat faster.
interpolation: smooth
speed: {min: 20, max: 60}        # pymycobot speed at s/e_max = 0 and 1
returns: {to: endurance, duration_s: 1.5}
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 1.0, joints: [15, 35, 30, 20, 0, 0]}      # leans back and turns away
  - {t: 1.8, joints: [18, 38, 32, 24, 0, 0]}      # cowers, a little further
