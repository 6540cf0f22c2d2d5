"""Puppeteering: a Pose's landmarks to a skeleton's bone rotations for other avatar
programs (``retarget``: the skeleton, its bones and the per-frame fit), and the One
Euro filter that smooths them (``smoothing``). ``app.export`` writes them as BVH and
streams them over VMC.
"""

from mocap.puppet.retarget import BONES, PARENT, Motion, Retargeter, Skeleton, retarget
from mocap.puppet.smoothing import OneEuro, OneEuroParams

__all__ = ["BONES", "PARENT", "Motion", "OneEuro", "OneEuroParams", "Retargeter", "Skeleton",
           "retarget"]
