# Golden test (tests/test_replay_golden.py): what replaying the recording must give.
# A synthetic instep kick (tests/test_physics_synth.py): the right foot meets the ball
# at ~17 m/s and it flies ~22 m/s into the goal.
recording: kick_synthetic.jsonl
expect:
  kicks: 1
  kick:                      # the first kick
    frame: [19, 21]          # the 15 fps frame its time falls in (t * 15), inclusive
    bone: r_foot
    foot_speed: [15.0, 20.0]
    exit_speed: [19.5, 25.0]
  goal: true
  out: false
