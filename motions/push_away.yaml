# Medium Dominance, avoidance (the paper's Table I and Fig. 3). Offsets from neutral.
name: push_away
kind: avoidance
description: >-
  Push away: the arm reaches a little toward the hand on the sensor side, then sweeps
  it to the robot's right (J1 negative) and follows through, as if brushing the hand
  aside, then comes back. Higher dislike makes the sweep faster.
interpolation: smooth
approaches_person: true          # heads toward the person: strike speed cap applies
speed: {min: 30, max: 50}
returns: {to: endurance, duration_s: 1.2}
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.6, joints: [0, -12, -15, 10, 0, 0]}     # reaches toward the hand
  - {t: 1.8, joints: [-40, -12, -15, 10, 0, 0]}   # sweeps it to the right
  - {t: 2.1, joints: [-42, -12, -15, 10, 0, 0]}   # follows through
