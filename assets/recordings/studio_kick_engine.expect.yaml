# Golden test: the ENGINE's estimate (not the truth) of a virtual-studio take of the
# DeepMimic kick clip: kickcap studio --motion kick --seconds 6 --out TAKE, then
# kickcap track TAKE --out studio_kick_engine.jsonl. As with the truth recording
# (studio_kick_truth), the left shin knocks the ball up the pitch once, a little later
# and harder than the truth does; no goal.
recording: studio_kick_engine.jsonl
expect:
  kicks: 1
  kick:
    frame: [32, 36]
    bone: l_shank
    # 2.7 m/s before the contact model of issue 19 (ankle in the leg's own plane, the
    # foot carried with the thigh between frames, steps split near the ball), 4.0 after
    exit_speed: [1.5, 5.0]
  goal: false
  out: false
  ball_moved_more_than: 0.5
  # The head and right forearm jump once (t 4.93 s). The left shank and foot too, in 2
  # frames from t 2.20 s: the engine's left hip-knee-toe plane swings by up to 100
  # degrees between those frames, and the ankle is placed in the leg's own plane.
  glitches_at_most: 4
