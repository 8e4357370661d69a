# yaml-language-server: $schema=./study.schema.json
# A study: `avoidctl study validate .` checks this file (every problem with its line),
# `avoidctl study plan . --participants 8` prints each participant's order of conditions,
# `avoidctl study run . --participant P01 --sim` runs one participant without hardware.
title: TITLE

# The profile every trial runs with: profile.yaml is a copy made by `study new`, so the
# study keeps the exact profile it ran with. A name (default, shy) or another path works.
profile: profile.yaml
# set: ["median_window=3"]    # --set KEY=VALUE overrides for every condition

# The paper's four worked examples (Section "Worked examples"): a friend meets jitter /
# strike (high Dominance) or deep breathing / push away (medium); an acquaintance meets
# deep breathing / push away (medium) or slumping / escape (low). A condition may also
# set `audience: 2` (how many people watch) and any profile key:
#   set: {friend.tolerance: 0.9}
conditions:
  - {name: friend-high, relationship: friend, dominance: high}
  - {name: friend-medium, relationship: friend, dominance: medium}
  - {name: acquaintance-medium, relationship: acquaintance, dominance: medium}
  - {name: acquaintance-low, relationship: acquaintance, dominance: low}
trials_per_condition: 1

# How a trial ends: at duration_s at the latest; earlier settle_s after the first
# avoidance (leave it out to always run duration_s); or when the experimenter presses e.
trial:
  duration_s: 10
  # settle_s: 3
  end_key: true

# latin_square (balanced: each condition once in each position, and with an even number
# of conditions each directly after each other once), random (seeded by `seed` and the
# participant's id) or fixed (the order above).
counterbalance: latin_square
seed: 0

# Shown to the participant before the first trial. The paper (Ethical considerations):
# "Users should be informed about the robot's personality and behaviors beforehand".
briefing: |
  This robot arm has a personality of its own. When your hand comes close it may put up
  with it for a while, showing its discomfort in small movements, and past its limit it
  may move away from your hand, push it aside, or make a quick movement toward it. It
  never touches you on purpose, and its speed is limited. You may stop at any time.
consent: The participant has read the information sheet and agreed to take part.

# Asked after each trial and once at the end. The semantic differentials are items of
# the Godspeed questionnaire (Bartneck, Kulic, Croft and Zoghbi 2009, "Measurement
# instruments for the anthropomorphism, animacy, likeability, perceived intelligence,
# and perceived safety of robots", International Journal of Social Robotics 1(1),
# 71-81), on its 5-point scales: perceived mind (anthropomorphism) and lifelikeness
# (animacy). Report them as Godspeed items, not as a validated scale of their own.
questionnaire:
  after_trial:
    - {id: humanlike, text: "Please rate your impression of the robot", kind: likert,
       points: 5, anchors: [Machinelike, Humanlike], source: Godspeed I (anthropomorphism)}
    - {id: conscious, text: "Please rate your impression of the robot", kind: likert,
       points: 5, anchors: [Unconscious, Conscious], source: Godspeed I (anthropomorphism)}
    - {id: alive, text: "Please rate your impression of the robot", kind: likert,
       points: 5, anchors: [Dead, Alive], source: Godspeed II (animacy)}
    - {id: lifelike, text: "Please rate your impression of the robot", kind: likert,
       points: 5, anchors: [Artificial, Lifelike], source: Godspeed II (animacy)}
    - {id: responsive, text: "Please rate your impression of the robot", kind: likert,
       points: 5, anchors: [Apathetic, Responsive], source: Godspeed II (animacy)}
    - {id: relaxed, text: "Please rate your emotional state", kind: likert,
       points: 5, anchors: [Anxious, Relaxed], source: Godspeed V (perceived safety)}
    - {id: described, text: "In your own words, what did the robot do and why?",
       kind: text, source: this study}
  at_end:
    - {id: comments, text: "Anything else you would like to tell us?", kind: text,
       source: this study}
