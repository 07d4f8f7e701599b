"""The training views of one outfit (SPEC.md), rendered headless with pyrender.

Cameras: ``views`` orthographic cameras around the vertical axis through the outfit's centre,
view ``k`` at azimuth ``360 k / views`` degrees (0 = in front, looking at the person's face;
90 = from the person's left). For a world point ``X``, with ``r``, ``u``, ``b`` the camera's
right, up and backward (towards the camera) unit vectors, ``c`` the outfit centre and ``h`` the
half-extent of the image in metres::

    x = r.(X - c) / h,   y = -u.(X - c) / h,   z = -b.(X - c)      (calib @ [X, 1])

so the point falls on pixel column ``(x + 1) W / 2`` and row ``(y + 1) H / 2`` (row 0 at the
top: the matrix includes the Y flip) and ``z`` (metres, 0 at the centre plane) grows with the
distance from the camera. ``depth`` stores that ``z`` of the nearest surface (``inf`` on the
background).

Passes, per view (see ``docs/shards.md``). The geometric ones are rasterised on the CPU at the
pixel centres (:mod:`lgnprep.geometry.raster`: exact float64 rays of the camera model, every
triangle double-sided); only the lit RGB image goes through OpenGL (pyrender, headless).

* per layer, alone: its nearest and farthest surface on every pixel's ray — the layer's front
  and back, either side of the cloth (an open garment's inside shows through its openings);
  ``mask_complete`` = a front surface found, or one of the layer's edges drawn there (cloth
  seen edge-on, thinner than a pixel);
* ``mask_visible``: the layer whose front depth is nearest; their union is the silhouette;
* ``mask_indicator``: whether the pixel's ray meets the layer inside its GIF region (SPEC.md):
  the majority of the GIF at 4 points spread over the layer's segment on the ray (from 5 mm
  in front of its front surface to its back surface) — the garment's region "seen from the
  camera", 0 in the plugs of its openings; the body's is its complete mask (its GIF is 1
  everywhere);
* ``normal_front`` / ``normal_back``: smooth vertex normals of the nearest / farthest surface in
  camera space (x right, y up, z towards the camera), encoded ``uint8 = round((n + 1) * 127.5)``,
  0 outside the silhouette;
* ``segmentation``: the visible layer's category label, the body split into skin and face
  (the head: the top eighth of the body's height); ``rgb``: lit, seeded colours and light.
"""

import time

import numba
import numpy as np

from lgnprep.appearance.colour import skin_tone
from lgnprep.appearance.fabric import TILE_M, fabric_texture
from lgnprep.appearance.lighting import sample_lights
from lgnprep.categories import LABEL_RGB, LABELS, preview_rgb
from lgnprep.config import RenderViewsConfig
from lgnprep.geometry.garment import GarmentField
from lgnprep.outfits.folder import load_appearance, load_outfit
from lgnprep.geometry.raster import edge_pixels, interpolate, nearest_and_farthest

#: The render-views section of the config (``lgnprep.config.RenderViewsConfig``).
DATASETS = ("rgb", "normal_front", "normal_back", "segmentation", "mask_complete", "mask_visible",
            "mask_indicator", "depth", "calib", "azimuth_deg")
HEAD_FRACTION = 0.125
#: The indicator mask: GIF samples per pixel along the layer's segment on the ray, and how far
#: (m) in front of the layer's front surface the segment starts (a single sheet seen through an
#: opening, or cloth seen edge-on, is judged on its near side instead of on the sheet itself,
#: where W jumps by 1). docs/shards.md, "Indicator masks".
INDICATOR_SAMPLES = 4
INDICATOR_LEAD_M = 0.005
#: Pieces of an indicator mask (or of its complement) smaller than this many pixels, away from
#: the layer's outline, are specks and take their surroundings' value.
INDICATOR_MIN_PIXELS = 4
__all__ = ["DATASETS", "LABELS", "LABEL_RGB", "cameras", "decode_normals", "render_outfit"]


def cameras(center, half, views):
    """``(views, distance)``: ``views = [(azimuth_deg, pose (4, 4) camera-to-world, calib (4, 4)),
    ...]`` (module docstring) and the cameras' distance from ``center`` (m)."""
    out = []
    distance = 4.0 * half
    for k in range(views):
        angle = 360.0 * k / views
        t = np.radians(angle)
        right = np.array([np.cos(t), 0.0, -np.sin(t)])
        up = np.array([0.0, 1.0, 0.0])
        back = np.array([np.sin(t), 0.0, np.cos(t)])
        pose = np.eye(4)
        pose[:3, 0], pose[:3, 1], pose[:3, 2] = right, up, back
        pose[:3, 3] = center + distance * back
        calib = np.eye(4)
        calib[0, :3], calib[1, :3], calib[2, :3] = right / half, -up / half, -back
        calib[:3, 3] = -calib[:3, :3] @ center
        out.append((angle, pose, calib))
    return out, distance


def _jitter(rgb, rng, amount):
    import colorsys

    h, s, v = colorsys.rgb_to_hsv(*rgb)
    h = (h + rng.uniform(-amount, amount) / 3) % 1.0
    s = float(np.clip(s * rng.uniform(1 - amount, 1 + amount), 0, 1))
    v = float(np.clip(max(v, 0.25) * rng.uniform(1 - amount, 1 + 2 * amount), 0.15, 1))
    return np.array(colorsys.hsv_to_rgb(h, s, v))


class _Timer:
    """Seconds per pass, summed into a shared ``timings`` dict."""

    def __init__(self, timings):
        self.timings = timings

    def __call__(self, key, start):
        self.timings[key] = self.timings.get(key, 0.0) + time.perf_counter() - start


def fit_frame(layers, margin):
    """``(center (3,), half)``: the outfit's bounding-box centre and the half-extent (metres) of
    a square image that holds it from every azimuth, plus ``margin``."""
    everything = np.concatenate([l.vertices for l in layers])
    low, high = everything.min(axis=0), everything.max(axis=0)
    center = (low + high) / 2
    radius_xz = np.linalg.norm((everything - center)[:, [0, 2]], axis=1).max()
    return center, max((high[1] - low[1]) / 2, radius_xz) * (1 + margin)


def _vertex_normals(vertices, faces):
    import trimesh

    return np.asarray(trimesh.Trimesh(vertices, faces, process=False).vertex_normals)


def _lit_primitive(pyrender, vertices, faces, normals, rgb=None, fabric=None, uv=None, roughness=0.8):
    """A lit, double-sided surface: its fabric texture (per face corner, tiles of ``TILE_M``
    metres) or one colour; smooth vertex ``normals (V, 3)``."""

    if fabric is None or uv is None:
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*rgb, 1.0], metallicFactor=0.0,
                                                      roughnessFactor=roughness, doubleSided=True)
        return pyrender.Primitive(positions=vertices.astype(np.float32), normals=normals.astype(np.float32),
                                  indices=faces.astype(np.uint32), material=material)
    texture = pyrender.Texture(source=fabric_texture(fabric), source_channels="RGB",
                               sampler=pyrender.Sampler(wrapS=10497, wrapT=10497))  # GL_REPEAT
    material = pyrender.MetallicRoughnessMaterial(baseColorTexture=texture, metallicFactor=0.0,
                                                  roughnessFactor=fabric["roughness"], doubleSided=True)
    corners = faces.reshape(-1)
    return pyrender.Primitive(positions=vertices[corners].astype(np.float32),
                              normals=normals[corners].astype(np.float32),
                              texcoord_0=(np.asarray(uv).reshape(-1, 2) / TILE_M).astype(np.float32),
                              indices=np.arange(len(corners), dtype=np.uint32).reshape(-1, 3), material=material)


def _light_pose(direction):
    """A pose whose -Z (the direction a pyrender light shines) points away from ``direction``
    (the unit vector towards the light)."""
    z = np.asarray(direction, dtype=np.float64)
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.99 else np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, 0], pose[:3, 1], pose[:3, 2] = x, np.cross(z, x), z
    return pose


class _Surface:
    """One layer as the rasteriser sees it: vertices, faces (the body's hair first, so that it
    wins a tie with the scalp), smooth vertex normals per face corner, and how many of the faces
    are hair."""

    def __init__(self, parts, hair_faces=0):
        """``parts``: ``[(vertices (V, 3), faces (F, 3), vertex normals (V, 3)), ...]``, the
        hair's first (its ``hair_faces`` triangles)."""
        stacked, triangles, normals, offset = [], [], [], 0
        for v, f, n in parts:
            f = np.asarray(f, dtype=np.int64)
            stacked.append(np.asarray(v, dtype=np.float64))
            triangles.append(f + offset)
            normals.append(n[f])  # (F, 3, 3)
            offset += len(v)
        self.vertices, self.faces = np.concatenate(stacked), np.concatenate(triangles)
        self.corner_normals = np.concatenate(normals)
        self.hair_faces = hair_faces


def _ordered_scene(pyrender, **kwargs):
    """A pyrender Scene that draws its meshes and sums its lights in the order they were added.

    pyrender keeps mesh and light nodes in sets, so their order followed memory addresses and
    changed from run to run: the winner of a depth tie between two layers and
    the rounding of the lights' sum in the shader changed with it (a level on a few pixels of
    the RGB image). Ordered, the same outfit and seed give the same image."""

    class OrderedScene(pyrender.Scene):
        def add_node(self, node, parent_node=None):
            order = self.__dict__.setdefault("_lgnprep_order", {})
            order.setdefault(node, len(order))
            return super().add_node(node, parent_node)

        def _ordered(self, nodes):
            return sorted(nodes, key=self._lgnprep_order.__getitem__)

        @property
        def mesh_nodes(self):
            return self._ordered(self._mesh_nodes)

        @property
        def light_nodes(self):
            return self._ordered(self._point_light_nodes | self._spot_light_nodes | self._directional_light_nodes)

    return OrderedScene(**kwargs)


class OutfitScene:
    """One outfit seen by ``views`` orthographic cameras of ``size`` pixels: per layer the
    triangles the geometric passes rasterise (the body's with its hair), and a pyrender scene of
    the lit meshes, with the outfit's lights, for the RGB image.

    ``frame``: ``(center (3,), half)`` of the cameras; by default :func:`fit_frame`.
    ``appearance``: :func:`lgnprep.outfits.folder.load_appearance`; without one (an analytic
    outfit) the garments take their category colours, jittered, and a light rig is drawn from ``rng``.
    """

    def __init__(self, layers, config, rng, frame=None, appearance=None):
        from lgnprep.render.gl import offscreen_renderer, pyrender_module

        pyrender = pyrender_module()
        self.layers, self.size = layers, config.size
        self.rgb_samples = 4 if config.antialias else 0
        center, self.half = frame if frame is not None else fit_frame(layers, config.margin)
        self.center = np.asarray(center, dtype=np.float64)
        self.views, self.distance = cameras(self.center, self.half, config.views)
        near, far = self.distance - 2 * self.half, self.distance + 2 * self.half
        if appearance is None:
            appearance = {"skin_rgb": skin_tone(rng), "lights": sample_lights(rng), "hair": None,
                          "fabrics": [None] * len(layers), "uv": [None] * len(layers)}
        rig, hair = appearance["lights"], appearance["hair"]
        self.scene = _ordered_scene(pyrender, bg_color=[0.0, 0.0, 0.0, 0.0],
                                    ambient_light=np.asarray(rig["ambient"], float))
        self.surfaces = []
        for k, layer in enumerate(layers):
            if k == 0:
                colour = np.asarray(appearance["skin_rgb"], dtype=float)
            else:
                colour = _jitter(np.asarray(preview_rgb(layer.category), dtype=float), rng, config.colour_jitter)
            normals = _vertex_normals(layer.vertices, layer.faces)
            lit = [_lit_primitive(pyrender, layer.vertices, layer.faces, normals, colour, appearance["fabrics"][k],
                                  appearance["uv"][k], roughness=0.6 if k == 0 else 0.8)]
            parts = [(layer.vertices, layer.faces, normals)]
            if k == 0 and hair is not None:  # the hair is drawn with the body
                hair_normals = _vertex_normals(hair["vertices"], hair["faces"])
                lit.append(_lit_primitive(pyrender, hair["vertices"], hair["faces"], hair_normals, hair["rgb"],
                                          roughness=0.5))
                parts.insert(0, (hair["vertices"], hair["faces"], hair_normals))
            self.scene.add(pyrender.Mesh(lit))
            self.surfaces.append(_Surface(parts, len(hair["faces"]) if k == 0 and hair is not None else 0))
        camera = pyrender.OrthographicCamera(xmag=self.half, ymag=self.half, znear=near, zfar=far)
        self.camera = self.scene.add(camera)
        for light in rig["lights"]:
            self.scene.add(pyrender.DirectionalLight(color=np.asarray(light["rgb"]), intensity=light["intensity"]),
                           pose=_light_pose(light["direction"]))
        self.corner_normals = np.concatenate([surface.corner_normals for surface in self.surfaces])
        self.renderer = offscreen_renderer(self.size, self.size)
        pixel = (np.arange(self.size) + 0.5) / self.size * 2 - 1  # pixel centres in [-1, 1]
        self.x_cam = pixel * self.half  # (W,) camera x of each column
        self.y_cam = -pixel * self.half  # (H,) camera y of each row

    def close(self):
        self.renderer.delete()

    def project(self, vertices, pose):
        """``(xy (V, 2), depth (V,))``: pixel coordinates (x right, y down, pixel centres at
        ``+ 0.5``) and distance from the camera of ``pose`` (the module docstring's model)."""
        offset = vertices - self.center
        scale = self.size / 2
        x = (offset @ pose[:3, 0] / self.half + 1) * scale
        y = (1 - offset @ pose[:3, 1] / self.half) * scale
        return np.stack([x, y], axis=1), self.distance - offset @ pose[:3, 2]

    # ---------------------------------------------------------------- passes of one view

    def depth_pass(self, pose):
        """Per layer alone: its front and back depth (distance from this camera, ``(L, H, W)``,
        ``inf`` / ``-inf`` where the layer is not on the ray), where its edges are drawn
        (``(L, H, W)`` bool: cloth seen edge-on, thinner than a pixel, covers no pixel centre),
        and the triangles of its front and back (``(L, H, W)`` int, -1 for none), numbered in
        the outfit's triangles (every layer's in turn), whose corners in pixels are returned
        too (``(F, 3, 2)``)."""
        size, layers = self.size, len(self.surfaces)
        front, back = np.full((layers, size, size), np.inf), np.full((layers, size, size), -np.inf)
        front_face, back_face = np.full((2, layers, size, size), -1, np.int64)
        edges = np.zeros((layers, size, size), bool)
        corners, first = [], 0
        for k, surface in enumerate(self.surfaces):
            xy, depth = self.project(surface.vertices, pose)
            triangles = xy[surface.faces]  # (F, 3, 2)
            nearest_and_farthest(triangles, depth[surface.faces], size, size, first,
                                 out=(front[k], back[k], front_face[k], back_face[k]))
            edges[k] = edge_pixels(triangles, size, size)
            corners.append(triangles)
            first += len(triangles)
        return front, back, edges, front_face, back_face, np.concatenate(corners)

    def indicator_pass(self, pose, front, back, complete, fields):
        """Each garment's indicator (docs/shards.md): the majority of its GIF at
        :data:`INDICATOR_SAMPLES` points spread over its segment on the pixel's ray, from
        :data:`INDICATOR_LEAD_M` in front of its front surface to its back surface; a pixel
        where only the layer's edges are drawn takes its nearest evaluated pixel's value; the
        body's is its complete mask (its GIF is 1 everywhere)."""
        import scipy.ndimage

        right, up, back_axis, eye = pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3]
        indicator = np.zeros_like(complete)
        indicator[0] = complete[0]
        steps = (np.arange(INDICATOR_SAMPLES) + 0.5) / INDICATOR_SAMPLES
        for index in range(1, len(self.layers)):
            inside = complete[index] & np.isfinite(back[index])
            if not inside.any():
                continue
            rows, cols = np.nonzero(inside)
            start = front[index][rows, cols] - INDICATOR_LEAD_M
            length = back[index][rows, cols] - start
            base = eye[None] + self.x_cam[cols, None] * right + self.y_cam[rows, None] * up
            votes = np.zeros(len(rows), np.int64)
            for step in steps:
                points = base - (start + step * length)[:, None] * back_axis
                votes += fields[index].gif(points, reorder=False) == 1  # rows: coherent
            layer = indicator[index]
            layer[rows, cols] = 2 * votes >= INDICATOR_SAMPLES
            edges_only = complete[index] & ~inside
            if edges_only.any():
                nearest = scipy.ndimage.distance_transform_edt(~inside, return_distances=False, return_indices=True)
                layer[edges_only] = layer[nearest[0][edges_only], nearest[1][edges_only]]
            _drop_specks(layer, complete[index])
        return indicator

    def normal_pass(self, pose, faces, layer, corners, silhouette):
        """A camera-space normal map, uint8 encoded: on every pixel of ``silhouette`` the smooth
        normal of triangle ``faces[layer[r, c], r, c]`` (``faces``, ``corners``:
        :meth:`depth_pass`'s)."""
        chosen = np.take_along_axis(faces, layer[None], axis=0)[0]
        world = interpolate(corners, self.corner_normals, np.where(silhouette, chosen, -1))
        rotation = np.stack([pose[:3, 0], pose[:3, 1], pose[:3, 2]])  # world -> camera
        return _camera_normals(world, rotation, silhouette)

    def hair_pass(self, front_face):
        """Where the hair is the body's nearest surface: ``(H, W)`` bool (``front_face``: the
        body's front triangles, :meth:`depth_pass`; the hair's come first)."""
        return (front_face >= 0) & (front_face < self.surfaces[0].hair_faces)

    def segmentation(self, nearest, silhouette, visible, hair):
        """The visible layer's label; the body split into hair, face (its top eighth) and skin."""
        body = self.layers[0].vertices[:, 1]
        head_from = body.max() - HEAD_FRACTION * (body.max() - body.min())  # world height of the chin
        labels = np.array([LABELS[l.category] if i else LABELS["skin"] for i, l in enumerate(self.layers)],
                          np.uint8)
        segmentation = np.where(silhouette, labels[nearest], 0).astype(np.uint8)
        head = (self.center[1] + self.y_cam > head_from)[:, None]  # orthographic: row = height
        segmentation[visible[0] & head] = LABELS["face"]
        segmentation[visible[0] & hair] = LABELS["hair"]
        return segmentation

    def rgb_pass(self, pose, silhouette):
        """Lit render (OpenGL): textures, the outfit's lights fixed in the world, its ambient
        light; one sample per pixel centre unless the config asks to anti-alias
        (:func:`lgnprep.render.gl.set_samples`)."""
        from lgnprep.render.gl import set_samples

        set_samples(self.renderer, self.rgb_samples)
        self.scene.set_pose(self.camera, pose)
        rgb, _ = self.renderer.render(self.scene)
        return np.where(silhouette[..., None], rgb[..., :3], 0)


def _empty_views(n_views, n_layers, size):
    return {
        "rgb": np.zeros((n_views, size, size, 3), np.uint8),
        "normal_front": np.zeros((n_views, size, size, 3), np.uint8),
        "normal_back": np.zeros((n_views, size, size, 3), np.uint8),
        "segmentation": np.zeros((n_views, size, size), np.uint8),
        "mask_complete": np.zeros((n_views, n_layers, size, size), bool),
        "mask_visible": np.zeros((n_views, n_layers, size, size), bool),
        "mask_indicator": np.zeros((n_views, n_layers, size, size), bool),
        "depth": np.full((n_views, size, size), np.inf, np.float32),
        "calib": np.zeros((n_views, 4, 4), np.float32),
        "azimuth_deg": np.zeros(n_views, np.float32),
    }


def render_outfit(folder, config=RenderViewsConfig(), seed=0, timings=None, frame=None):
    """Every view of one outfit as a dict of arrays (``DATASETS``); ``frame``: see
    :class:`OutfitScene`."""
    tick = _Timer({} if timings is None else timings)
    start = time.perf_counter()
    meta, layers = load_outfit(folder)
    rng = np.random.default_rng(seed)
    scene = OutfitScene(layers, config, rng, frame, load_appearance(folder, meta))
    fields = [None] + [GarmentField(l.vertices, l.faces) for l in layers[1:]]
    out = _empty_views(len(scene.views), len(layers), config.size)
    tick("setup", start)
    try:
        for v, (angle, pose, calib) in enumerate(scene.views):
            out["calib"][v], out["azimuth_deg"][v] = calib, angle
            start = time.perf_counter()
            front, back, edges, front_face, back_face, corners = scene.depth_pass(pose)
            nearest, farthest = _layers_on_rays(front, back, edges, scene.distance, out["mask_complete"][v],
                                                out["mask_visible"][v], out["depth"][v])
            silhouette = nearest >= 0
            visible = out["mask_visible"][v]
            tick("depth", start)
            start = time.perf_counter()
            out["mask_indicator"][v] = scene.indicator_pass(pose, front, back, out["mask_complete"][v], fields)
            tick("indicator", start)
            start = time.perf_counter()
            out["normal_front"][v] = scene.normal_pass(pose, front_face, nearest, corners, silhouette)
            out["normal_back"][v] = scene.normal_pass(pose, back_face, farthest, corners, silhouette)
            hair = scene.hair_pass(front_face[0])
            tick("normals", start)
            out["segmentation"][v] = scene.segmentation(nearest, silhouette, visible, hair)
            start = time.perf_counter()
            out["rgb"][v] = scene.rgb_pass(pose, silhouette)
            tick("rgb", start)
    finally:
        scene.close()
    return {"meta": meta, "layer_names": [l.name for l in layers],
            "layer_categories": [l.category for l in layers], **out}


def _drop_specks(mask, layer, smallest=INDICATOR_MIN_PIXELS):
    """Flip, in place, the 8-connected pieces of ``mask`` and of its complement within
    ``layer`` under ``smallest`` pixels that lie 2 or more pixels inside the layer's outline
    (where the layer is thicker than them): the specks a region boundary grazing a pixel
    centre leaves. Nearer the outline the layer itself is that thin, and they stay."""
    import scipy.ndimage

    eight = np.ones((3, 3), bool)
    core = scipy.ndimage.binary_erosion(layer, structure=eight, iterations=2)
    for value in (True, False):
        labels, count = scipy.ndimage.label((mask == value) & layer, structure=eight)
        if not count:
            continue
        sizes = np.bincount(labels.ravel())
        outline = np.zeros(count + 1, bool)
        outline[np.unique(labels[layer & ~core])] = True
        speck = (sizes < smallest) & ~outline
        speck[0] = False
        mask[speck[labels]] = not value


@numba.njit(cache=True, nogil=True)
def _layers_on_rays(front, back, edges, distance, complete, visible, depth):
    """Per pixel, from the layers' front and back depths ``(L, H, W)``: the nearest and the
    farthest layer (``(H, W)`` int, -1 off the silhouette; the first of equal depths), and in
    place the complete masks (front found or an edge drawn), the visible masks (the nearest
    layer's) and the depth of the nearest surface from the centre plane (``inf`` off it)."""
    layers, height, width = front.shape
    nearest = np.full((height, width), -1, np.int64)
    farthest = np.full((height, width), -1, np.int64)
    for row in range(height):
        for col in range(width):
            near, far = -1, -1
            for k in range(layers):
                found = front[k, row, col] < np.inf
                complete[k, row, col] = found or edges[k, row, col]
                if found and (near < 0 or front[k, row, col] < front[near, row, col]):
                    near = k
                if back[k, row, col] > -np.inf and (far < 0 or back[k, row, col] > back[far, row, col]):
                    far = k
            nearest[row, col], farthest[row, col] = near, far
            if near >= 0:
                visible[near, row, col] = True
                depth[row, col] = front[near, row, col] - distance
    return nearest, farthest


@numba.njit(cache=True, nogil=True)
def _encode_normals(world, rotation, mask, out):
    height, width = mask.shape
    for row in range(height):
        for col in range(width):
            if not mask[row, col]:
                continue
            camera = rotation @ world[row, col]
            length = max(np.sqrt(camera[0] ** 2 + camera[1] ** 2 + camera[2] ** 2), 1e-12)
            for k in range(3):
                out[row, col, k] = min(max(np.round((camera[k] / length + 1) * 127.5), 0), 255)


def _camera_normals(world, rotation, mask):
    """World normals ``(H, W, 3)`` rotated into the camera frame, normalised, encoded
    ``uint8 = round((n + 1) * 127.5)``; 0 outside ``mask``."""
    out = np.zeros(world.shape, np.uint8)
    _encode_normals(np.ascontiguousarray(world, dtype=np.float64), np.ascontiguousarray(rotation, dtype=np.float64),
                    np.ascontiguousarray(mask), out)
    return out


def decode_normals(encoded):
    """``uint8`` normal map -> float normals (zero outside the silhouette)."""
    normals = encoded.astype(np.float64) / 127.5 - 1.0
    return np.where((encoded > 0).any(axis=-1, keepdims=True), normals, 0.0)
