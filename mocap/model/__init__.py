"""What every layer shares: cameras and rigs (``rig``: the OpenCV camera model, the
rig YAML, projection and triangulation), the person's lengths (``body``), the 14
landmarks and their JSON Lines recording (``pose``), the two-ray and DLT geometry
(``geometry``), and reading YAML with errors that name the file (``yamlfile``).
"""

from mocap.model.body import Body, BodyError
from mocap.model.pose import JOINTS, J, Pose, PoseFormatError, PoseWriter, Recording
from mocap.model.rig import ROLES, Camera, Rig, RigError
from mocap.model.yamlfile import read_yaml

__all__ = ["JOINTS", "ROLES", "Body", "BodyError", "Camera", "J", "Pose", "PoseFormatError",
           "PoseWriter", "Recording", "Rig", "RigError", "read_yaml"]
