"""``lgnprep garments show``: a contact sheet of a library, each garment on its body."""

from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb, variant_of
from lgnprep.garments.library import list_library, load_garment
from lgnprep.viz.meshes import contact_sheet


def library_sheet(library, out):
    """Contact-sheet PNG of a library on its bodies (front and side); returns the garment count."""
    items, bodies = [], {}
    for folder in list_library(library):
        garment = load_garment(folder)
        spec = garment.meta["body"]
        key = (tuple(sorted(spec["phenotype"].items())), spec["pose"])
        if key not in bodies:
            bodies[key] = make_body(spec["phenotype"], spec["pose"])
        body = bodies[key]
        items.append((
            f"{garment.id}\n{garment.category} {variant_of(garment.meta) or ''}",
            [(body.vertices, body.faces, preview_rgb("body")), (garment.vertices, garment.faces, (0.3, 0.5, 0.85))],
        ))
    contact_sheet(out, items, columns=min(6, len(items)))
    return len(items)
