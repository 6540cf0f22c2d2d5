# Golden test: standing behind the ball, shifting weight and waving both arms - not a
# kick. The ball must stay where it is.
recording: wave_synthetic.jsonl
expect:
  kicks: 0
  goal: false
  out: false
  ball_moved_less_than: 0.01
