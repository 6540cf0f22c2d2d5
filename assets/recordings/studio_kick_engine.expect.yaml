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
    exit_speed: [1.5, 4.0]
  goal: false
  out: false
  ball_moved_more_than: 0.5
  glitches_at_most: 2      # the head and right forearm jump once (t 4.93 s)
