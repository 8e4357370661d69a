# yaml-language-server: $schema=./profile.schema.json
# The default avoidctl personality: the constants of Yonezawa et al., "Preliminary
# Prototyping of Avoidance Behaviors Triggered by a User's Physical Approach to a Robot".
# Every number says where it comes from. Check an edited copy with:
#   avoidctl profiles validate personalities/NAME.yaml
name: default
description: >-
  The paper's robot: friend and acquaintance fitted to its worked examples,
  stranger and partner chosen from Hall's proxemic zones.
relationship: friend    # who it faces unless --relationship says otherwise
dominance: medium       # PAD Dominance: deep breathing / push away (Table I)
decay: 0.7              # c, the paper's example value (s_t = n_t + 0.7 s_{t-1})

clamp:                  # the paper's HC-SR04 clamp
  min_cm: 2             # the sensor's near limit...
  below_min_cm: 0       # ...below it the hand counts as touching
  max_cm: 450           # the sensor's far limit (datasheet 2-450 cm)...
  above_max_cm: 700     # ...beyond it nobody is there (past Hall's public zone)
idle_floor: 0.01        # endurance while s > 1% of e_th; below it the robot rests
missing_reading:
  hold_s: 0.5           # a lost reading keeps the last one for 5 frames (10 fps)
  then_cm: 700          # then counts as nobody there (same as above_max_cm)
median_window: 1        # median over the last N raw readings; 1 = off, as in the paper
zone_n:                 # `calibrate curve --zone Z` fits n through Z's bounds (Hall):
  near: 0.8             # n at the zone's near bound (as the stranger's anchor at 46 cm)
  far: 0.2              # n at its far bound

robot:
  # Neutral waiting pose, J1..J6 degrees: leaning a little toward the sensor side (+x),
  # forearm forward, wrist bowed; every motion starts and ends here.
  neutral_deg: [0, -10, -50, -30, 0, 0]
  neutral_speed_pct: 20   # slow and calm: going to, resting at and returning to neutral

safety:
  # The myCobot 280's limits (J1 +-168, J2 +-140, J3 +-150, J4 +-150, J5 -155..160,
  # J6 +-180; pymycobot robot_info) less a margin of 8-10 degrees, which also keeps
  # inside older firmware's J2 +-135, J4 +-145 and J5 +-165.
  joint_limits_deg:
    - [-160, 160]
    - [-130, 130]
    - [-140, 140]
    - [-140, 140]
    - [-145, 150]
    - [-170, 170]
  max_speed_pct: 80          # of the 280's 150 deg/s; nothing moves faster
  strike_max_speed_pct: 50   # a strike stays non-painful (the paper's Ethics section)
  max_step_deg: 8            # largest change of any joint between two 0.1 s frames (80 deg/s)

relationships:
  # n = a*exp(b*d) for d < personal_space_cm, else 0. a and b are fitted through two
  # anchors {distance_cm, n}; `avoidctl profiles show` prints the fitted values.
  # The paper's rule: a friend's e_th is lower and e_max higher than an acquaintance's,
  # and the gap e_max - e_th is smaller for an acquaintance (harder to show feelings).
  stranger:
    anchors:
      - {distance_cm: 46, n: 0.8}    # Hall: intimate/personal boundary, strongly disliked
      - {distance_cm: 122, n: 0.4}   # Hall: personal/social boundary, still felt
    personal_space_cm: 213   # Hall: end of the social zone's close phase (122-213 cm)
    tolerance: 2.4           # e_th above the acquaintance's: feelings hidden longest
    max_dislike: 2.7         # e_max: the smallest gap (0.3) of all relationships
    amplitude_gain: 0.7      # motions restrained before a stranger (the paper: gains follow social context)
    speed_gain: 0.8          # ...and slower
  acquaintance:
    anchors:
      - {distance_cm: 30, n: 0.56}   # the paper: n ~ 0.56 at 30 cm (s saturates ~1.87 < e_th)
      - {distance_cm: 20, n: 0.616}  # avoidance at frame 11 at 20 cm needs n in (0.612, 0.617]
    personal_space_cm: 122   # Hall: outer bound of the personal zone
    tolerance: 2.0           # e_th(acq), the paper's value
    max_dislike: 2.5         # e_max(acq): lower than the friend's; gap 0.5 < friend's 2.25
    amplitude_gain: 0.85     # somewhat restrained: feelings are harder to show
    speed_gain: 0.9          # ...and a little slower
  friend:
    anchors:
      - {distance_cm: 30, n: 0.25}   # the paper: n ~ 0.25 at 30 cm (avoidance at frame 7)
      - {distance_cm: 10, n: 0.4}    # avoidance at frame 3 at 10 cm needs n in (0.342, 0.441]
    personal_space_cm: 76    # Hall: end of the personal zone's close phase (46-76 cm)
    tolerance: 0.75          # e_th(friend), the paper's value
    max_dislike: 3.0         # e_max(friend): higher than the acquaintance's (the paper)
    amplitude_gain: 1.0      # the motions as designed
    speed_gain: 1.0          # the speeds as designed
  partner:
    anchors:
      - {distance_cm: 10, n: 0.2}    # close contact still bothers a little
      - {distance_cm: 46, n: 0.02}   # Hall: at the intimate zone's bound, almost nothing
    personal_space_cm: 46    # Hall: outer bound of the intimate zone
    tolerance: 0.5           # e_th lowest: casual rejection is easiest with a partner
    max_dislike: 4.0         # e_max highest: real tolerance is greatest
    amplitude_gain: 1.1      # most open: the fullest gestures
    speed_gain: 1.0          # but no faster than with a friend

motions:                     # the paper's Table I, files in motions/
  low: {endurance: slumping, avoidance: escape}
  medium: {endurance: deep_breathing, avoidance: push_away}
  high: {endurance: jitter, avoidance: strike}
