"""``lgnprep garments show``: a contact sheet of a library, each garment on its body."""

from lgnprep.appearance.fabric import face_colours
from lgnprep.body.anny_body import make_body
from lgnprep.categories import preview_rgb, variant_of
from lgnprep.errors import LgnprepError
from lgnprep.garments.engine import laid_face_by_face
from lgnprep.garments.library import list_library, load_garment
from lgnprep.garments.place import unplace
from lgnprep.viz.meshes import contact_sheet

GARMENT_RGB = (0.3, 0.5, 0.85)


def panel_meshes(garment, colour):
    """The garment's flat sewing panels as meshes facing each view (front: the x-y plane, side:
    the z-y plane)."""
    return flat_panels(garment.pattern, colour)


def flat_panels(pattern, colour):
    """Flat sewing panels ``pattern`` ``(F, 3, 2)`` as meshes facing each view (:func:`panel_meshes`)."""
    import numpy as np

    corners = pattern.reshape(-1, 2)
    faces = np.arange(len(corners)).reshape(-1, 3)
    zeros = np.zeros(len(corners))
    front = np.stack([corners[:, 0], corners[:, 1], zeros], axis=1)
    side = np.stack([zeros, corners[:, 1], corners[:, 0]], axis=1)
    return {"front": [(front, faces, colour)], "side": [(side, faces, colour)]}


#: Colours of a designed garment's stitches on its panels (one per stitch, in turn).
STITCH_RGB = ((0.9, 0.2, 0.15), (0.95, 0.7, 0.1), (0.2, 0.7, 0.3), (0.6, 0.25, 0.75), (0.1, 0.75, 0.8))


def stitches(faces, pattern):
    """``[(K, 2, 2, 2) flat segments per stitch]``: the sewn edges of a garment on its flat
    panels, both sides of each (an edge of the mesh whose two faces lay it flat in different places),
    grouped into stitches (runs of such edges between one pair of panels, joined at their ends),
    longest first."""
    import numpy as np
    import scipy.sparse
    import scipy.sparse.csgraph

    from lgnprep.garments.engine import pattern_panels

    faces = np.asarray(faces, np.int64)
    panels = pattern_panels(pattern)
    corner_edges = np.stack([faces, np.roll(faces, -1, axis=1)], axis=2).reshape(-1, 2)  # (3F, 2), face-major
    key = np.sort(corner_edges, axis=1)
    order = np.lexsort((key[:, 1], key[:, 0]))
    key = key[order]
    pair = np.flatnonzero((key[1:] == key[:-1]).all(axis=1))
    first, second = order[pair], order[pair + 1]

    def flat(edge_rows):  # (K, 2 points, 2): the corner edge's two flat points
        face, k = edge_rows // 3, edge_rows % 3
        return np.stack([pattern[face, k], pattern[face, (k + 1) % 3]], axis=1)

    # sewn: the edge's two faces lay it flat in different places (two panels, or one panel's two
    # edges, as a sleeve's underarm seam joins them)
    one, other = flat(first), flat(second)
    same_way = corner_edges[first, 0] == corner_edges[second, 0]
    other = np.where(same_way[:, None, None], other, other[:, ::-1])
    sewn = ~np.all(np.isclose(one, other, rtol=0.0, atol=1e-12), axis=(1, 2))
    first, second, ends = first[sewn], second[sewn], key[pair][sewn]
    if not len(ends):
        return []
    count = int(faces.max()) + 1
    # a stitch joins two panels: its edges, those of one pair of panels joined end to end (a pant's
    # inseams and crotch seams meet at the crotch, each its own stitch)
    pairs = np.sort(np.stack([panels[first // 3], panels[second // 3]], axis=1), axis=1)
    _, pair_of = np.unique(pairs, axis=0, return_inverse=True)
    pair_of = pair_of.reshape(-1)
    group = np.zeros(len(ends), np.int64)
    for p in np.unique(pair_of):
        mine = pair_of == p
        graph = scipy.sparse.coo_matrix((np.ones(int(mine.sum())), (ends[mine, 0], ends[mine, 1])), shape=(count, count))
        _, label = scipy.sparse.csgraph.connected_components(graph, directed=False)
        group[mine] = p * count + label[ends[mine, 0]]

    runs = [np.stack([flat(first[group == g]), flat(second[group == g])], axis=1) for g in np.unique(group)]
    return sorted(runs, key=lambda run: -len(run))


def _strips(segments, width, depth, view):
    """Thin quads along flat ``segments`` ``(K, 2, 2)``, ``depth`` in front of the panels."""
    import numpy as np

    a, b = segments[:, 0], segments[:, 1]
    along = b - a
    normal = np.stack([-along[:, 1], along[:, 0]], axis=1)
    normal *= width / 2 / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    quad = np.stack([a - normal, a + normal, b + normal, b - normal], axis=1).reshape(-1, 2)
    zeros = np.full(len(quad), depth)
    points = (np.stack([quad[:, 0], quad[:, 1], zeros], axis=1) if view == "front"
              else np.stack([zeros, quad[:, 1], quad[:, 0]], axis=1))
    base = 4 * np.arange(len(segments))[:, None]
    faces = np.concatenate([base + [0, 1, 2], base + [0, 2, 3]])
    return points, np.concatenate([faces, faces[:, ::-1]])  # both sides


def stitch_names(folder):
    """The stitches of a designed garment's ``pattern.json`` as ``a.edge = b.edge`` (names of
    letters, digits and underscores, cut to 24 characters; the first 32), or [] where it has none or it does
    not read as one."""
    import json
    import re

    from lgnprep.io.safety import read_text

    path = folder / "pattern.json"
    if not path.is_file() or path.is_symlink():
        return []
    try:
        stitches = json.loads(read_text(path, "pattern.json", 1 << 20)).get("stitches", [])
        clean = lambda text: re.sub(r"[^A-Za-z0-9_]", "", str(text))[:24]  # noqa: E731
        return [" = ".join(f"{clean(side['panel'])}.{clean(side['edge'])}" for side in pair) for pair in stitches[:32]]
    except (LgnprepError, OSError, RecursionError, ValueError, TypeError, KeyError, AttributeError):
        return []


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
            views = panel_meshes(garment, colour)
            sewn = stitches(garment.faces, garment.pattern)
            names = stitch_names(folder)
            if names:  # a designed garment: its stitches drawn on its panels, a colour each (the names listed)
                width = 0.25 * float(cloth["edge_m"]) if cloth and "edge_m" in cloth else 0.005
                draw_stitches(views, sewn, width)
            label = f"{garment.id}\n{cloth['panels'] if cloth else ''} panels"
            if names:  # the colours tell the stitches apart; the names say what is sewn to what
                label += f", {len(names)} stitches (coloured):" + "".join(f"\n{line}" for line in _stitch_lines(names))
            items.append((label, views))
    contact_sheet(out, items, columns=min(6, len(items)))
    return len(list_library(library))


def draw_stitches(views, runs, width):
    """Append to ``views`` (:func:`flat_panels`) each stitch of ``runs`` (:func:`stitches`) as thin
    strips ``width`` wide along both its edges, a colour a stitch (:data:`STITCH_RGB` in turn)."""
    for k, run in enumerate(runs):
        rgb = STITCH_RGB[k % len(STITCH_RGB)]
        for view in views:
            views[view].append((*_strips(run.reshape(-1, 2, 2), width, 0.002, view), rgb))
    return views


def _stitch_lines(names, most=6):
    """A sheet title's lines for a garment's stitches: each (:func:`_short`), or past ``most`` of
    them, each kind of stitch once with its count (``"side x2"``, ``"armhole = cap_front x2"``)."""
    if len(names) <= most:
        return [_short(name) for name in names]
    kinds = {}
    for name in names:
        ends = [part.strip().rpartition(".")[2] for part in name.split("=")]
        kind = ends[0] if len(set(ends)) == 1 else " = ".join(ends)
        kinds[kind] = kinds.get(kind, 0) + 1
    return [f"{kind} x{count}" if count > 1 else kind for kind, count in kinds.items()]


def _short(name):
    """A stitch's name for a sheet's title: ``"side: front_left = back_left"`` where both its
    edges have one name, else as it is (``"front.right = back.left"``)."""
    parts = [part.strip().rpartition(".") for part in name.split("=")]
    if len(parts) == 2 and parts[0][2] == parts[1][2] and parts[0][0] and parts[1][0]:
        return f"{parts[0][2]}: {parts[0][0]} = {parts[1][0]}"
    return name
