"""Layer 0: the anny body, its pose library and its skinning."""

from lgnprep.body.poses import get_pose, pose_library, pose_names

__all__ = ["get_pose", "pose_library", "pose_names"]
