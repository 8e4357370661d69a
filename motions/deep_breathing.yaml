# Medium Dominance, endurance (the paper's Table I). Offsets from the profile's neutral pose.
name: deep_breathing
kind: endurance
description: >-
  Noticeable endurance: the arm rises and opens as if drawing a deep breath, pauses at
  the top, and sinks back as it breathes out: 4 s of keyframes, a 5 s cycle at the
  least dislike (tempo 0.8). The higher the dislike, the deeper and quicker the breaths
  (down to a 2.5 s cycle at tempo 1.6).
interpolation: smooth
loop: true
scales: both             # s/e_th sets the depth and the pace of the breaths
tempo_range: [0.8, 1.6]  # cycle rate at intensity 0 and 1
speed_pct: 30
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 1.8, joints: [0, -6, 12, 10, 0, 0]}       # breathing in: rises, chest opens
  - {t: 2.4, joints: [0, -6, 12, 10, 0, 0]}       # holds the breath
  - {t: 4.0, joints: [0, 0, 0, 0, 0, 0]}          # breathes out
