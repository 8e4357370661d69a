# A masked avoidance (honne and tatemae): what the robot shows, before an audience, for an
# avoidance it feels but holds back. Offsets from neutral.
name: glance_away
kind: avoidance
description: >-
  Glance away: a small, polite turn of the head and wrist away from the hand, as a
  person looks aside instead of stepping back, held a moment, then back to what it was
  doing. A tenth of an escape's reach, and slow: it does not say "go away".
interpolation: smooth
speed: {min: 15, max: 30}        # pymycobot speed at s/e_max = 0 and 1: never brisk
returns: {to: endurance, duration_s: 1.0}
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.6, joints: [8, 3, 0, 4, 0, 6]}         # turns a little aside, wrist bowed
  - {t: 1.2, joints: [9, 3, 0, 5, 0, 6]}         # holds the glance
