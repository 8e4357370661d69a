# High Dominance, avoidance (the paper's Table I and Fig. 3). Offsets from neutral.
name: strike
kind: avoidance
description: >-
  Strike: after a brief wind-up the arm stretches straight out toward the hand on the
  sensor side, holds there for a beat, and draws back. Its speed is capped by the
  profile's strike_max_speed_pct so that contact is never painful.
interpolation: smooth
approaches_person: true          # the strike speed cap applies
speed: {min: 30, max: 50}
returns: {to: endurance, duration_s: 1.2}
keyframes:
  - {t: 0.0, joints: [0, 0, 0, 0, 0, 0]}
  - {t: 0.3, joints: [0, 4, -6, -6, 0, 0]}        # winds up, drawing back slightly
  - {t: 1.7, joints: [0, -40, 30, 45, 0, 0]}      # stretches straight out toward the hand
  - {t: 1.9, joints: [0, -40, 30, 45, 0, 0]}      # holds
