# Golden test: the studio performing the DeepMimic punch clip
# (kickcap studio --motion punch --seconds 6): no kick, the ball stays where it rests.
recording: studio_punch_truth.jsonl
expect:
  kicks: 0
  goal: false
  out: false
  ball_moved_less_than: 0.01
