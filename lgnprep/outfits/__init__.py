"""Outfits: garments layered on the body by the combination rules."""
