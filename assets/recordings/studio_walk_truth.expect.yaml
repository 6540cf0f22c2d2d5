# Golden test: the studio performing the DeepMimic walk clip
# (kickcap studio --motion walk --seconds 6). The actor walks into the ball and nudges
# it along at under 1 m/s - touches, not a kick (events.kick_min_dv).
recording: studio_walk_truth.jsonl
expect:
  kicks: 0
  goal: false
  out: false
  ball_moved_more_than: 0.2
