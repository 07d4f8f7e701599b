"""The contract of the official LGN code (github ``alakhag/lgn``, read, not copied: it has no
licence), written down as data and small functions. ``docs/export.md`` explains each item.

What its loaders read (``libs/data.py``: ``TrainData``, ``ImageDataset``):

* ``RENDERS/<combo>/`` for each of the four combos below (``os.listdir`` of every one):
  only ``<stem>.png`` (RGB 512 x 512) and ``<stem>.pgn.png``; ``stem.split('_')`` gives exactly
  ``pose, pant, shirt, coat, skirt, dress`` (an absent garment is the empty string);
* the labels of each layer at a path that depends on the combo (:func:`label_paths`), pickles
  with keys :data:`BODY_KEYS` (body) or :data:`GARMENT_KEYS`;
* complete and indicator masks ``<id>_mask.png``, ``<id>_ind.png`` beside the garment's folder
  without the ``LABELS/`` prefix (:func:`mask_paths`).

Geometry is in the frame of ``CALLIBS``: orthographic, metres, +Y up, the person facing +Z,
``image x = X``, ``image y = Y + 0.34`` and then negated by the network's ``query`` (row 0 at
the top), so the image holds ``X in (-1, 1)``, ``Y in (-1.34, 0.66)``; the trainers' evaluation
grid is that box with ``Z in (-1, 1)``.
"""

import re

import numpy as np

from lgnprep.categories import LGN_NAME_SLOTS

#: ``libs/assets.py``: the one camera of every item.
CALLIBS = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.34], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
IMAGE_SIZE = 512
#: The box of the trainers' evaluation grid (origin ``[-1, -1.34, -1]``, 256 cells of 2/256).
FRAME_LOW = np.array([-1.0, -1.34, -1.0])
FRAME_HIGH = np.array([1.0, 0.66, 1.0])
#: Where a body's bounding-box centre goes: the centre of the image.
FRAME_CENTER = (FRAME_LOW + FRAME_HIGH) / 2
#: The official combos and the inner layers each one needs, inside out.
COMBOS = {"shirt_pant_coat": ("shirt", "pant"), "pant_shirt_coat": ("pant", "shirt"),
          "skirt_shirt": ("skirt", "shirt"), "dress": ("dress",)}
#: A coat as the last layer: read by the loader only in ``shirt_pant_coat``.
COAT_READ = ("shirt_pant_coat",)
#: Combos whose body label is ``smpl_female.pkl`` (else ``smpl.pkl``).
FEMALE_BODY = ("skirt_shirt", "dress")
BODY_KEYS = ("surface_pts", "nmls", "P", "sdf")
GARMENT_KEYS = BODY_KEYS + ("ind_surface_pts", "ind_nmls", "ind_P", "ind_sdf", "ind_edges")
#: The official SDF decoder ends in ``1 - 2 sigmoid``: targets are clipped into this range.
SDF_LIMIT = 0.99


def official_combo(categories):
    """``(combo, None)`` for an outfit's garment categories inside out, or ``(None, reason)``.

    The combo is chosen by the inner layers; a coat may come last (the loader reads it only in
    ``shirt_pant_coat``)."""
    garments = tuple(categories)
    core = garments[:-1] if len(garments) > 1 and garments[-1] == "coat" else garments
    for combo, inner in COMBOS.items():
        if core == inner:
            return combo, None
    return None, (f"layers {' < '.join(garments)}: the official loader reads only "
                  + ", ".join(" < ".join(inner) + " (+ coat)" for inner in COMBOS.values()))


def safe_id(text):
    """A name for the ``_``-split file name: every character but letters, digits and ``-`` -> ``-``."""
    return re.sub(r"[^A-Za-z0-9-]", "-", str(text))


def stem(pose, ids):
    """``<pose>_<pant>_<shirt>_<coat>_<skirt>_<dress>``; ``ids``: ``{category: safe id}``."""
    return "_".join([pose] + [ids.get(category, "") for category in LGN_NAME_SLOTS])


def label_paths(combo, pose, ids):
    """``{layer category: pickle path}`` (relative to the root) the loader reads for an item."""
    base = f"LABELS/posed_individual_garments/pose_{pose}"
    garments = f"LABELS/GARMENTS/{combo}/pose_{pose}"
    paths = {"body": f"{base}/{'smpl_female' if combo in FEMALE_BODY else 'smpl'}.pkl"}
    inner = COMBOS[combo]
    first = inner[0]
    paths[first] = f"{base}/{first}/{ids[first]}_data.pkl"
    if len(inner) > 1:
        second = inner[1]
        paths[second] = f"{garments}/{ids[first]}/{ids[second]}/{ids[second]}_data.pkl"
    if "coat" in ids:
        folder = "/".join([ids[c] for c in inner])
        paths["coat"] = f"{garments}/{folder}/Coats/{ids['coat']}_data.pkl"
    return paths


def mask_paths(label_path, garment_id):
    """``(complete mask, indicator mask)`` paths of a garment beside its label path, without the
    ``LABELS/`` prefix (``ImageDataset``)."""
    folder = label_path.removeprefix("LABELS/").rsplit("/", 1)[0]
    return f"{folder}/{garment_id}_mask.png", f"{folder}/{garment_id}_ind.png"


def project(points, size=IMAGE_SIZE, calib=CALLIBS):
    """``(rows, cols)`` float pixel coordinates of points ``(N, 3)`` as the official network
    samples its features: ``calib`` then the y flip of ``query``, then ``index``'s pixel
    centres (``((u + 1) / 2) * size - 0.5``)."""
    xyz = points @ calib[:3, :3].T + calib[:3, 3]
    u, v = xyz[:, 0], -xyz[:, 1]
    return (v + 1) / 2 * size - 0.5, (u + 1) / 2 * size - 0.5
