"""Pure functions on arrays: winding numbers, watertight remesh, SDF, GIF, topology."""

from lgnprep.geometry.gif import gif, open_region
from lgnprep.geometry.sdf import signed_distance
from lgnprep.geometry.topology import mesh_topology
from lgnprep.geometry.watertight import watertight
from lgnprep.geometry.winding import winding_number, winding_occupancy
from lgnprep.geometry.garment import GarmentField

__all__ = [
    "GarmentField",
    "gif",
    "mesh_topology",
    "open_region",
    "signed_distance",
    "watertight",
    "winding_number",
    "winding_occupancy",
]
