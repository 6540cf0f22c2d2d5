"""The PyBullet world the avatar kicks the ball in (imports ``mocap``, never ``app``).

One file a part, each named for what it owns: ``world`` (the world, stepped one pose
frame at a time: 16 fixed 240 Hz steps), ``pitch`` (grass, goal and net), ``ball``
(a size-5 ball and its air forces), ``avatar`` (12 capsule bones driven by a Pose),
``skeleton`` (landmarks to bones, and in between frames), ``hooks`` (the loop's named
points, in order), ``events`` (kicks, goals, out of play), ``rules`` (when the ball
goes back), ``replay`` (a recording through the physics, headless), ``config``
(``configs/physics.yaml``, checked at load) and ``bullet`` (the one place pybullet is
imported).
"""
