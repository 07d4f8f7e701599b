"""What the renders look like: UVs and fabrics of garments, skin tones, hair, light.

Everything is drawn from explicit seeds and recorded (garment fabrics in ``garment.yaml``, an
outfit's skin, hair and light in ``outfit.json``), so the same seed gives the same images. None
of it touches the geometry the ground truth is computed on.
"""
