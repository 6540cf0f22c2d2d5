# Golden test: the same kick with the ball 8 cm to the kicker's right of where the foot
# sweeps. The foot strikes its left side and it goes wide, out over the goal line.
recording: kick_synthetic.jsonl
ball: [0.20, 0.30]
expect:
  kicks: 1
  kick:
    frame: [19, 21]
    bone: r_foot
    exit_speed: [16.0, 22.0]
  goal: false
  out: goal_line
