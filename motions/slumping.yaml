# Low Dominance, endurance (the paper's Table I). Offsets from the profile's neutral pose.
name: slumping
kind: endurance
description: >-
  Subdued endurance: the arm slowly sinks and folds in on itself, the shoulder easing
  back, the forearm dropping and the wrist hanging like a bowed head, stays slumped with
  a faint heave, and straightens a little before sinking again. The higher the dislike,
  the deeper the slump.
interpolation: smooth
loop: true
scales: amplitude        # s/e_th sets how deep it sinks
speed_pct: 25            # slow, heavy
keyframes:               # t in s; J1..J6 in degrees
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 2.5, joints: [0, 10, -25, -30, 0, 0]}     # sunk and folded
  - {t: 5.0, joints: [0, 8, -20, -25, 0, 0]}      # a faint heave
  - {t: 7.5, joints: [0, 10, -25, -30, 0, 0]}     # sinks back
  - {t: 10.0, joints: [0, 0, 0, 0, 0, 0]}         # straightens before the next slump
