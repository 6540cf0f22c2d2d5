# Golden test: the ENGINE's estimate (not the truth) of a soccer shot in the virtual
# studio: the second shot of `kickcap demo`'s program (drive_l@0.7, a left-footed
# instep drive with a run-up, foot 17.4 m/s at contact in the studio's truth),
# cut from frames 75-119 of
#   kickcap studio --program drive@0.8,drive_l@0.7,drive@1,drive_l@0.5,drive@0.6 \
#       --seconds 19 --out TAKE && kickcap track TAKE --out ENGINE.jsonl
# The ball lies where the clip's foot passes (app/studio/soccer.py: (-0.10, 0.20)).
# The left foot strikes it once, hard, into the goal.
recording: studio_drive_l_engine.jsonl
ball: [-0.10, 0.20]
expect:
  kicks: 1
  kick:
    frame: [93, 96]
    bone: l_foot
    foot_speed: [14.0, 21.0]
    exit_speed: [16.0, 24.0]
  goal: true
  out: false
  ball_moved_more_than: 10.0
  glitches_at_most: 4      # both shanks and feet jump in the swing (t 5.8-6.3 s): the
                           # engine loses the raised back foot for a frame or two
