"""Garment libraries: procedural garments, real-mesh import, MakeHuman clothes."""
