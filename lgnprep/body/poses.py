"""The pose library (data in ``poses.yaml``): named poses as bone rotations."""

from functools import lru_cache
from importlib import resources

import yaml

from lgnprep.errors import LgnprepError

POSE_FILE = "poses.yaml"


@lru_cache(maxsize=None)
def pose_library():
    """``{pose name: {bone label: (rx, ry, rz) degrees}}`` in the file's order."""
    text = resources.files("lgnprep.body").joinpath(POSE_FILE).read_text()
    data = yaml.safe_load(text)
    library = {}
    for name, bones in data.items():
        bones = bones or {}
        for bone, rotation in bones.items():
            if not (isinstance(rotation, list) and len(rotation) == 3):
                raise LgnprepError(f"{POSE_FILE}: pose {name!r}, bone {bone!r}: expected [rx, ry, rz]")
        library[name] = {bone: tuple(float(a) for a in rot) for bone, rot in bones.items()}
    return library


def pose_names():
    """Names of the library's poses, the rest pose first."""
    return list(pose_library())


def get_pose(name):
    """Bone rotations of one pose; a clear error for an unknown name."""
    library = pose_library()
    if name not in library:
        raise LgnprepError(f"unknown pose {name!r} (known: {', '.join(library)})")
    return library[name]
