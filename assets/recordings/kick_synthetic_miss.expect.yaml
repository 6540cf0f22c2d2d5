# Golden test: the same kick with the ball well to the side: the foot misses it.
recording: kick_synthetic.jsonl
ball: [0.55, 0.30]
expect:
  kicks: 0
  goal: false
  out: false
  ball_moved_less_than: 0.01
