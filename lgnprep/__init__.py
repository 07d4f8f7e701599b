"""lgnprep: training data and ground truth for layered-garment reconstruction (LGN)."""

__version__ = "0.1.0"
