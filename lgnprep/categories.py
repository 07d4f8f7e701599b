"""The vocabulary of lgnprep, stated once: garment categories and their variants, layer slots,
segmentation labels and their colours.

Every stage reads these tables instead of writing the names again: the garment library and the
combination rules (categories, variants, the sleeve order), the renderer (segmentation labels,
preview colours), the network (one decoder slot per layer kind) and the export to the official
LGN layout (its file-name slots and BGR colours). ``tests/test_vocabulary.py`` checks that they
agree.
"""

#: Garment categories (SPEC.md, "Dataset synthesis"), in library order.
CATEGORIES = ("shirt", "coat", "dress", "pant", "skirt")
#: Layer 0 of every outfit.
BODY = "body"

#: Sleeve variants of the sleeved categories, shortest first.
SLEEVES = ("none", "short", "long")
#: Length variants of pants.
LENGTHS = ("long", "short")
SLEEVED = ("shirt", "coat", "dress")
#: Sleeve length order, for the combination rule "inner sleeves never shorter than outer".
SLEEVE_ORDER = {name: rank for rank, name in enumerate(SLEEVES)}

#: Every (category, variant) the synthesizer makes: the sleeve for tops, the length for pants,
#: None for skirts.
VARIANTS = (
    ("shirt", "none"), ("shirt", "short"), ("shirt", "long"),
    ("coat", "none"), ("coat", "short"), ("coat", "long"),
    ("dress", "none"), ("dress", "short"), ("dress", "long"),
    ("pant", "long"), ("pant", "short"),
    ("skirt", None),
)

#: Boundary loops of each category (a coat's neck, front slit and hem are one loop).
EXPECTED_LOOPS = {"shirt": 4, "dress": 4, "coat": 3, "pant": 3, "skirt": 2}


def opening_counts(category, sleeve=None):
    """The numbers of openings a garment of this kind may have: ``EXPECTED_LOOPS``, and for a
    sleeveless shirt or dress also 2 (strapless: the arms leave through the top) and 3 (halter:
    one strap round the neck)."""
    if category in ("shirt", "dress") and sleeve == "none":
        return (2, 3, 4)
    return (EXPECTED_LOOPS[category],)

#: Network layer slots: one decoder per kind of layer, the body first.
NET_SLOTS = (BODY, "shirt", "pant", "coat", "skirt", "dress")

#: Segmentation labels (PGN style: one per garment category, plus body regions and hair).
LABELS = {"background": 0, "skin": 1, "face": 2, "shirt": 3, "pant": 4, "coat": 5, "skirt": 6, "dress": 7,
          "hair": 8}
#: Labels of the body (layer 0) in the segmentation.
BODY_LABELS = ("skin", "face", "hair")
N_LABELS = len(LABELS)

#: The official LGN segmentation colours, as its code gives them: BGR (OpenCV order).
LGN_BGR = {"shirt": (0, 65, 145), "pant": (65, 0, 65), "coat": (65, 145, 0), "skirt": (65, 0, 145),
           "dress": (145, 65, 65)}
#: Colours of the body labels (our choice; the official code has no body labels).
BODY_LABEL_RGB = {"background": (0, 0, 0), "skin": (220, 180, 150), "face": (255, 220, 190), "hair": (255, 0, 0)}
#: RGB colour of each segmentation label (garments: the official colours, BGR reversed).
LABEL_RGB = {LABELS[name]: rgb for name, rgb in BODY_LABEL_RGB.items()}
LABEL_RGB.update({LABELS[name]: bgr[::-1] for name, bgr in LGN_BGR.items()})

#: The official LGN file name ``<pose>_<pant>_<shirt>_<coat>_<skirt>_<dress>``: its garment slots.
LGN_NAME_SLOTS = ("pant", "shirt", "coat", "skirt", "dress")

#: Base colour of the body in previews and renders (RGB, 0-1).
SKIN_RGB = (0.86, 0.68, 0.55)


def preview_rgb(category):
    """RGB (0-1) of a layer in previews: the body's skin, a garment's official colour."""
    if category == BODY:
        return SKIN_RGB
    return tuple(c / 255 for c in LGN_BGR[category][::-1])


def variant_of(meta):
    """The variant of a garment's metadata: its sleeve, its length, or None."""
    return meta.get("sleeve") or meta.get("length")
