"""kickcap's engine: camera images and a rig in, a 14-landmark Pose out (numpy and
OpenCV only; it never imports ``physics`` or ``app``).

Subpackages, in the order a frame goes through them (``docs/design.md`` maps each
step of the paper to its file):

- ``model``: what every layer shares: the rig of cameras, the body's lengths, the
  Pose and its recording format, the point and ray geometry;
- ``calibration``: a rig from synchronised videos of a ChArUco board;
- ``views``: one camera's analysis (the paper's HPM and TPM): silhouette, contour and
  its Lv maxima, labelled features, the top view's arm-free region and axis;
- ``fusion``: the frame set to 3D (the paper's 3DPM): view selection, triangulation,
  the trunk, hands, feet, elbows and knees;
- ``engine``: the thin stateful :class:`~mocap.engine.Engine` that runs those steps
  frame after frame, its settings, and where each view's analysis runs;
- ``puppet``: a Pose to bone rotations for other avatars (retargeting, smoothing).

``metrics`` scores estimated poses against ground truth (``kickcap eval``).
"""
