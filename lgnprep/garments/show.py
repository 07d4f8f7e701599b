"""``lgnprep garments show``: a contact sheet of a library, each garment on its body."""

from lgnprep.appearance.fabric import face_colours
from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb, variant_of
from lgnprep.garments.engine import laid_face_by_face
from lgnprep.garments.library import list_library, load_garment
from lgnprep.garments.place import unplace
from lgnprep.viz.meshes import contact_sheet

GARMENT_RGB = (0.3, 0.5, 0.85)


def panel_meshes(garment, colour):
    """The garment's flat sewing panels as meshes facing each view (front: the x-y plane, side:
    the z-y plane)."""
    import numpy as np

    corners = garment.pattern.reshape(-1, 2)
    faces = np.arange(len(corners)).reshape(-1, 3)
    zeros = np.zeros(len(corners))
    front = np.stack([corners[:, 0], corners[:, 1], zeros], axis=1)
    side = np.stack([zeros, corners[:, 1], corners[:, 0]], axis=1)
    return {"front": [(front, faces, colour)], "side": [(side, faces, colour)]}


def library_sheet(library, out):
    """Contact-sheet PNG of a library on its bodies (front and side), an automatically placed
    garment also as its file had it; returns the garment count."""
    items, bodies = [], {}
    for folder in list_library(library):
        garment = load_garment(folder)
        spec = garment.meta["body"]
        key = (tuple(sorted(spec["phenotype"].items())), spec["pose"])
        if key not in bodies:
            bodies[key] = make_body(spec["phenotype"], spec["pose"])
        body = bodies[key]
        title = f"{garment.id}\n{garment.category} {variant_of(garment.meta) or ''}"
        placement = garment.meta.get("placement") or {}
        if "scale" in placement:  # placed automatically: the file's position too
            items.append((f"{title}\nas imported", [(body.vertices, body.faces, preview_rgb("body")),
                                                   (unplace(garment.vertices, placement), garment.faces, GARMENT_RGB)]))
            title += "\nplaced"
        colour = face_colours(garment.fabric, garment.uv) if garment.fabric else GARMENT_RGB
        cloth = garment.meta.get("cloth")
        if cloth:
            stretch = cloth["stretch"]
            title += (f"\nstretch {stretch['median']:.3f} ({stretch['p05']:.2f}-{stretch['p95']:.2f}), "
                      f"in {cloth['penetration_m'] * 100:.1f} cm")
        items.append((title, [(body.vertices, body.faces, preview_rgb("body")),
                              (garment.vertices, garment.faces, colour)]))
        if garment.pattern is not None and not laid_face_by_face(garment.pattern):  # a fitted import: no panels
            items.append((f"{garment.id}\n{cloth['panels'] if cloth else ''} panels", panel_meshes(garment, colour)))
    contact_sheet(out, items, columns=min(6, len(items)))
    return len(list_library(library))
