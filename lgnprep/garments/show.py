"""``lgnprep garments show``: a contact sheet of a library, each garment on its body."""

from lgnprep.appearance.fabric import face_colours
from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb, variant_of
from lgnprep.garments.library import list_library, load_garment
from lgnprep.garments.place import unplace
from lgnprep.viz.meshes import contact_sheet

GARMENT_RGB = (0.3, 0.5, 0.85)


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
        items.append((title, [(body.vertices, body.faces, preview_rgb("body")),
                              (garment.vertices, garment.faces, colour)]))
    contact_sheet(out, items, columns=min(6, len(items)))
    return len(list_library(library))
