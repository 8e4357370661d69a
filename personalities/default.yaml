# yaml-language-server: $schema=./profile.schema.json
# The default avoidctl personality: the constants of Yonezawa et al., "Preliminary
# Prototyping of Avoidance Behaviors Triggered by a User's Physical Approach to a Robot".
# Every number says where it comes from. Check an edited copy with:
#   avoidctl profiles validate personalities/NAME.yaml
name: default
description: >-
  The paper's robot: friend and acquaintance fitted to its worked examples, stranger
  and partner by the paper's rules at Hall's zone bounds: the less close, the later it avoids.
relationship: friend    # who it faces unless --relationship says otherwise
dominance: medium       # PAD Dominance: deep breathing / push away (Table I)
decay: 0.7              # c, the paper's example value (s_t = n_t + 0.7 s_{t-1})

clamp:                  # the paper's HC-SR04 clamp
  min_cm: 2             # the sensor's near limit...
  below_min_cm: 0       # ...below it the hand counts as touching
  max_cm: 450           # the sensor's far limit (datasheet 2-450 cm)...
  above_max_cm: 700     # ...beyond it nobody is there (far past every personal space)
idle_floor: 0.01        # endurance while s > 1% of e_th; below it the robot rests
missing_reading:
  hold_s: 0.5           # a lost reading keeps the last one for 5 frames (10 fps)
  then_cm: 700          # then counts as nobody there (same as above_max_cm)
sensor:                 # a sensor that sends no reading at all (unplugged, wrong sketch):
  stale_after_s: 1      # shown and recorded as stale after 1 s (10 frames) without one
  lost_after_s: 5       # the run ends after 5 s (exit 3, arm to neutral); the start
                        # waits as long for the first lines
median_window: 1        # median over the last N raw readings; 1 = off, as in the paper
zone_n:                 # `calibrate curve --zone Z` fits n through Z's bounds (Hall):
  near: 0.8             # n at the zone's near bound: strongly disliked
  far: 0.2              # n at its far bound

robot:
  # Neutral waiting pose, J1..J6 degrees: leaning a little toward the sensor side (+x),
  # forearm forward, wrist bowed; every motion starts and ends here.
  neutral_deg: [0, -10, -50, -30, 0, 0]
  neutral_speed_pct: 20   # slow and calm: going to, resting at and returning to neutral
  # A servo hotter than this (get_servo_temps, asked once a second) stops the run: serial
  # bus servos like the 280's (e.g. Feetech STS/SCS) cut out at their own 70 degC limit
  # by default, and 65 stops the run with a margin before one would go limp.
  max_servo_temp_c: 65    # degC; halt, back to neutral, held, exit 4
  # Where the distance sensor sits relative to the arm's base (g_base in the myCobot 280
  # URDF), facing the user's approach; `run --ros2` publishes it on /tf_static.
  sensor_mount:
    xyz_m: [0.2, 0, 0.05]   # 20 cm ahead of the base on the sensor side, 5 cm up
    rpy_deg: [0, 0, 0]      # facing +x, away from the arm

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
  #
  # Who avoids first. For a hand held still at d, s_t = n(d) (1 - c^t) / (1 - c), and
  # with one c for all four (none overrides decay) the first avoidance, the first frame
  # with s_t > e_th, depends on r = n(d) / ((1 - c) e_th) alone: none if r <= 1 (s
  # saturates at or below e_th), else the sooner the larger r. The paper: where true
  # feelings are hard to express "the time to reach the limit becomes longer", and its
  # honne/tatemae section warns against showing real feelings bluntly while the
  # relationship is not close. So at every distance inside both personal spaces a
  # stranger is avoided no sooner than an acquaintance, an acquaintance no sooner than a
  # friend, a friend no sooner than a partner ("never" the latest of all). That holds if,
  # wherever the closer of two avoids, the other's r is at most its r, and wherever it
  # does not, the other's r is <= 1 (tests/test_relationship_order.py walks 5-120 cm).
  #
  # Closeness: each one's place on a scale from 0 to 1, strictly rising stranger <
  # acquaintance < friend < partner (these are the defaults: 0, 1/3, 2/3, 1). `-r 0.5`
  # is a relationship between two neighbours: ln a, b and ln e_th interpolated linearly
  # (n a geometric blend), personal space, e_max, decay and gains linearly. Then ln r is
  # linear in closeness, so the first avoidance at a fixed distance moves monotonically
  # from one neighbour's to the other's (tests/test_closeness.py walks 0..1 by 0.01).
  # With these values the first avoidance (stranger / acquaintance / friend / partner)
  # is at frame 13 / 7 / 3 / 2 at 10 cm, never / 11 / 4 / 3 at 20 cm, never / never / 7
  # / 5 at 30 cm; the robot avoids at all only closer than 11.8 / 22.3 / 34.5 / 40.3 cm.
  #
  # Stranger: the most disliked at every distance (n above the acquaintance's from 5 to
  # 122 cm, and felt out to 213 cm), hidden the longest (e_th the highest): s stays below
  # e_th unless the hand is closer than 11.8 cm, and even at 5 cm the robot avoids only
  # at 1.0 s. For the order, n where the acquaintance stops avoiding (22.3 cm) must be
  # <= (1 - c) e_th = 0.72: it is 0.68. (With 0.8 at 46 cm, n(30) was 0.93 and the robot
  # avoided a stranger the soonest of all four: frames 3/4/5/8 at 10/20/30/50 cm.)
  stranger:
    anchors:
      - {distance_cm: 46, n: 0.6}    # Hall: intimate/personal bound (acquaintance: 0.47)
      - {distance_cm: 122, n: 0.4}   # Hall: personal/social bound, still felt (acq.: 0.22)
    personal_space_cm: 213   # Hall: end of the social zone's close phase (122-213 cm)
    closeness: 0             # the far end of the scale
    tolerance: 2.4           # e_th the highest: feelings hidden longest
    max_dislike: 2.7         # e_max below the friend's (the paper), the smallest gap (0.3) of all;
                             # not lowered to 2.5: that would only make its one late avoidance
                             # blunter (intensity ~ e_th/e_max: 0.96 instead of 0.89)
    amplitude_gain: 0.7      # motions restrained before a stranger (the paper: gains follow social context)
    speed_gain: 0.8          # ...and slower
  acquaintance:
    anchors:
      # 0.556, not 0.555: both n(30) = 0.556 ~ 0.56 and s -> 0.556/0.3 = 1.853 ~ 1.85 to
      # the paper's two places, where 0.555 sits on the rounding edge of 0.55/0.56
      - {distance_cm: 30, n: 0.556}  # the paper: n ~ 0.56 at 30 cm, s saturates at 1.85 < e_th
      - {distance_cm: 20, n: 0.614}  # frame 11 at 20 cm needs n in (0.6121, 0.6174]; the fit gives
                                     # n(10) = 0.678, frame 7 at 10 cm (needs (0.6538, 0.6800])
    personal_space_cm: 122   # Hall: outer bound of the personal zone
    closeness: 0.3333333333333333   # 1/3 (the default), written out to the last digit
    tolerance: 2.0           # e_th(acq), the paper's value
    max_dislike: 2.5         # e_max(acq): lower than the friend's; gap 0.5 < friend's 2.25
    amplitude_gain: 0.85     # somewhat restrained: feelings are harder to show
    speed_gain: 0.9          # ...and a little slower
  friend:
    anchors:
      - {distance_cm: 30, n: 0.25}   # the paper: n ~ 0.25 at 30 cm (avoidance at frame 7)
      - {distance_cm: 10, n: 0.4}    # avoidance at frame 3 at 10 cm needs n in (0.342, 0.441]
    personal_space_cm: 76    # Hall: end of the personal zone's close phase (46-76 cm)
    closeness: 0.6666666666666666   # 2/3 (the default)
    tolerance: 0.75          # e_th(friend), the paper's value
    max_dislike: 3.0         # e_max(friend): higher than the acquaintance's (the paper)
    amplitude_gain: 1.0      # the motions as designed
    speed_gain: 1.0          # the speeds as designed
  # Partner: the close end, one step past the friend. The paper's friend-vs-acquaintance
  # rule carried on, in the order the paper lists them (stranger, acquaintance, friend,
  # partner): the closer, the easier casual rejection (e_th lower) and the greater the
  # real tolerance (e_max higher). Disliked the least (n about 3/4 of the friend's at
  # every distance, and only inside Hall's intimate zone) yet shown the soonest and the
  # mildest (intensity ~ e_th/e_max = 0.13): the honne a partner can be shown. For the
  # order, n >= (0.5/0.75) n(friend) wherever the friend avoids (closer than 34.5 cm).
  # (With 0.2 at 10 cm and 0.02 at 46 cm the robot avoided a partner later than a friend
  # at 5 cm and from 8 cm out, and never from 15 cm out: later than an acquaintance.)
  partner:
    anchors:
      - {distance_cm: 10, n: 0.3}    # close contact bothers, less than a friend's (0.4)
      - {distance_cm: 30, n: 0.19}   # at 30 cm less than a friend's 0.25
    personal_space_cm: 46    # Hall: outer bound of the intimate zone
    closeness: 1             # the close end of the scale
    tolerance: 0.5           # e_th lowest: casual rejection is easiest with a partner
    max_dislike: 4.0         # e_max highest: real tolerance is greatest
    amplitude_gain: 1.1      # most open: the fullest gestures
    speed_gain: 1.0          # but no faster than with a friend

motions:                     # the paper's Table I, files in motions/
  low: {endurance: slumping, avoidance: escape}
  medium: {endurance: deep_breathing, avoidance: push_away}
  high: {endurance: jitter, avoidance: strike}

# Honne and tatemae (the paper's Future Work): revealing real feelings bluntly distresses
# people "when the relationship does not yet feel close to the user or when others are
# present and watching", so before an audience the robot shows less than it feels. What
# it feels (s, the felt avoidances) never changes; what it shows does, by the audience's
# weight w = min(1, (A / audience_full) ** audience_exponent) for A people watching:
# the endurance shows 1 - (1 - shown) * w of its intensity, and an avoidance shows only
# above e_th * (1 + threshold_raise * w); one felt but held back plays masked_motion.
# Off here, so this profile is the paper's model: turn it on with
#   --set expression.enabled=true      (and give the audience: run --audience N, or digits)
expression:
  enabled: false            # the paper's model: what is shown is what is felt
  audience_full: 3          # three watchers are a full audience: more change nothing
  audience_exponent: 0.5    # each further watcher adds less (social impact theory,
                            # Latane 1981: impact grows as N^t, t < 1): w = 0.58 for one
  stranger:                 # the strongest mask: no closeness to excuse bluntness, and
    shown: 0.3              # a stranger's s peaks at 2.56 (at 0 cm), under the public
    threshold_raise: 0.5    # threshold 2.4 * 1.29 = 3.1 for one watcher: it only glances away
    masked_motion: glance_away
  acquaintance:
    shown: 0.4              # strong too: "harder to show feelings" (the paper)
    threshold_raise: 0.4    # e_th 2.0 -> 2.46 for one watcher: s passes it only at a touch
    masked_motion: glance_away
  friend:
    shown: 0.7              # a friend is shown most of it
    threshold_raise: 0.2    # a little later in public
    masked_motion: glance_away
  partner:
    shown: 0.9              # little mask before a partner: the honne a partner can be shown
    threshold_raise: 0.05   # almost as soon as felt
    masked_motion: glance_away

# Long-term endurance (the paper's Future Work: "near-threshold dislike is repeatedly
# induced without crossing the limit"). Strain counts the seconds s spends above
# near_fraction * e_th, halving every half_life_s, and lowers the tolerance to
# e_th * max(floor, 1 - gain_per_s * strain): a hand kept just short of the limit, again
# and again, sets the avoidance off in the end; rest restores it. `run --person ID`
# carries a person's strain from one run to the next. Off here (the paper's model).
long_term:
  enabled: false            # the paper's model: e_th stays as it is
  near_fraction: 0.8        # "near the threshold": above 80 % of e_th
  gain_per_s: 0.01          # 10 s near the limit lower e_th by 10 %...
  half_life_s: 300          # ...and five minutes' rest halve that
  floor: 0.6                # e_th never falls below 60 % of itself
