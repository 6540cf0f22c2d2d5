# Golden test: ground truth of the virtual studio performing the DeepMimic kick clip
# (kickcap studio --motion kick --seconds 6; its truth.jsonl). The clip is a high front
# kick: the actor steps back and kicks at head height, so the foot never sweeps low
# through a ball on the ground. Coming forward again, the left shin knocks the ball
# (resting at ball.rest) a metre or so up the pitch: a kick event, no goal.
recording: studio_kick_truth.jsonl
expect:
  kicks: 1
  kick:
    frame: [31, 34]
    bone: l_shank
    exit_speed: [0.9, 2.5]
  goal: false
  out: false
  ball_moved_more_than: 0.2
