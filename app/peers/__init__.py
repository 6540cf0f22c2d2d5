"""Peers: generic learned baselines that the engine is measured against, never part of
it. Each runs an off-the-shelf estimator on a take's views and writes an ordinary pose
recording, so ``kickcap eval TAKE --poses P`` scores it exactly as it scores the
engine (``mediapipe_pose``: MediaPipe Pose on every view, triangulated by DLT; what
``kickcap peer`` runs). Their packages are optional extras (``pip install -e
'.[peers]'``), imported only when a peer runs; the engine (``mocap``) never imports
anything here.
"""
