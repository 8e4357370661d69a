# High Dominance, endurance (the paper's Table I). Offsets from the profile's neutral pose.
name: jitter
kind: endurance
description: >-
  Restless endurance, like a jiggling leg: small, quick bounces of the wrist with a
  twitch of the base from side to side, never quite still. The higher the dislike, the
  larger and faster the jiggle.
interpolation: linear
loop: true
scales: both
tempo_range: [0.7, 1.3]
speed_pct: 60            # quick enough to reach each bounce within a frame
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.1, joints: [2, 0, 0, 4, 0, 0]}
  - {t: 0.2, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.3, joints: [-2, 0, 0, 4, 0, 0]}
  - {t: 0.4, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.5, joints: [1, 0, 0, 3, 2, 0]}
  - {t: 0.6, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.7, joints: [-1, 0, 0, 4, -2, 0]}
  - {t: 0.8, joints: [0, 0, 0, 0, 0, 0]}
