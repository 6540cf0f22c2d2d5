# The person's dimensions, in metres (kickcap.body, mocap/model/body.py documents each field).
# One file is read by both the virtual studio's actor and the engine: measure yours.
height: 1.70           # floor to the top of the head, standing
head_size: 0.23        # chin to the top of the head
shoulder_width: 0.36   # between the two shoulder joint centres
hip_width: 0.18        # between the two hip joint centres
shoulder_height: 0.26  # mid-shoulder above the torso point (the paper's D)
upper_arm: 0.29        # shoulder joint centre to elbow joint centre
forearm: 0.44          # elbow joint centre to the hand tip (hand included)
hand: 0.18             # wrist to the hand tip (part of forearm)
thigh: 0.42            # hip joint centre to knee joint centre
shank: 0.51            # knee joint centre to the toe tip (foot flat, ankle at rest)
lower_leg: 0.42        # knee joint centre to ankle joint centre (part of shank's chain)
foot: 0.24             # heel to toe tip
ankle_height: 0.08     # ankle joint centre above the floor, standing
