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

Passes, per view (see ``docs/shards.md``):

* per layer, alone: a depth render from the camera and from the opposite camera (mirrored) —
  the layer's front and back surfaces, either side of the cloth (double-sided: an open
  garment's inside shows through its openings); ``mask_complete`` = front depth found, or the
  layer's wireframe drawn there (cloth seen edge-on, thinner than a pixel);
* ``mask_visible``: the layer whose front depth is nearest; their union is the silhouette;
* ``mask_indicator``: the layer's GIF (SPEC.md) at the midpoint between its front and back
  surface along the pixel's ray — the garment's region "seen from the camera", 0 in the plugs
  of its openings; the body's is its complete mask (its GIF is 1 everywhere);
* ``normal_front`` / ``normal_back``: smooth vertex normals of the nearest / farthest surface in
  camera space (x right, y up, z towards the camera), encoded ``uint8 = round((n + 1) * 127.5)``,
  0 outside the silhouette;
* ``segmentation``: the visible layer's category label, the body split into skin and face
  (the head: the top eighth of the body's height); ``rgb``: lit, seeded colours and light.
"""

import time

import numpy as np

from lgnprep.categories import LABEL_RGB, LABELS, preview_rgb
from lgnprep.config import RenderViewsConfig
from lgnprep.geometry.garment import GarmentField
from lgnprep.outfits.folder import load_appearance, load_outfit

#: The render-views section of the config (``lgnprep.config.RenderViewsConfig``).
RenderConfig = RenderViewsConfig
DATASETS = ("rgb", "normal_front", "normal_back", "segmentation", "mask_complete", "mask_visible",
            "mask_indicator", "depth", "calib", "azimuth_deg")
HEAD_FRACTION = 0.125
__all__ = ["DATASETS", "LABELS", "LABEL_RGB", "RenderConfig", "cameras", "decode_normals", "render_outfit"]


def cameras(center, half, views):
    """``[(azimuth_deg, pose (4, 4) camera-to-world, calib (4, 4)), ...]`` (module docstring)."""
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


def _linear_depth(raw, near, far):
    """pyrender 0.1.45 linearizes every depth buffer with the perspective formula; undo it."""
    found = raw > 0
    z_ndc = np.zeros_like(raw, dtype=np.float64)
    z_ndc[found] = (far + near - 2.0 * near * far / raw[found]) / (far - near)
    distance = near + (z_ndc + 1.0) / 2.0 * (far - near)
    return np.where(found, distance, np.inf)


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


def _flat_primitive(pyrender, vertices, faces):
    """Normal-coloured, unlit, double-sided: the depth, mask and normal passes."""
    normals = _vertex_normals(vertices, faces)
    encoded = np.concatenate([(normals + 1) / 2, np.ones((len(normals), 1))], axis=1).astype(np.float32)
    return pyrender.Primitive(positions=vertices.astype(np.float32), normals=normals.astype(np.float32),
                              color_0=encoded, indices=faces.astype(np.uint32),
                              material=pyrender.MetallicRoughnessMaterial(doubleSided=True))


def _lit_primitive(pyrender, vertices, faces, rgb=None, fabric=None, uv=None, roughness=0.8):
    """A lit, double-sided surface: its fabric texture (per face corner, tiles of ``TILE_M``
    metres) or one colour; smooth normals."""
    from lgnprep.appearance.fabric import TILE_M, fabric_texture

    normals = _vertex_normals(vertices, faces)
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


class OutfitScene:
    """One outfit in a pyrender scene: per layer a lit mesh and a flat normal-coloured mesh (the
    body's with its hair), an orthographic camera, the outfit's lights, an offscreen renderer of
    ``size`` pixels.

    ``frame``: ``(center (3,), half)`` of the cameras; by default :func:`fit_frame`.
    ``appearance``: :func:`lgnprep.outfits.folder.load_appearance`; without one (an analytic
    outfit) the garments take their category colours, jittered, and a light rig is drawn from ``rng``.
    """

    def __init__(self, layers, config, rng, frame=None, appearance=None):
        from lgnprep.appearance.colour import skin_tone
        from lgnprep.appearance.lighting import sample_lights
        from lgnprep.render.gl import offscreen_renderer, pyrender_module

        self.pyrender = pyrender = pyrender_module()
        self.layers, self.size = layers, config.size
        self.rgb_samples = 4 if config.antialias else 0
        center, self.half = frame if frame is not None else fit_frame(layers, config.margin)
        self.center = np.asarray(center, dtype=np.float64)
        self.views, self.distance = cameras(self.center, self.half, config.views)
        self.near, self.far = self.distance - 2 * self.half, self.distance + 2 * self.half
        self.scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.0, 0.0, 0.0])
        if appearance is None:
            appearance = {"skin_rgb": skin_tone(rng), "lights": sample_lights(rng), "hair": None,
                          "fabrics": [None] * len(layers), "uv": [None] * len(layers)}
        hair = appearance["hair"]
        self.lit, self.flat, self.hair = [], [], None
        for k, layer in enumerate(layers):
            if k == 0:
                colour = np.asarray(appearance["skin_rgb"], dtype=float)
            else:
                colour = _jitter(np.asarray(preview_rgb(layer.category), dtype=float), rng, config.colour_jitter)
            lit = [_lit_primitive(pyrender, layer.vertices, layer.faces, colour, appearance["fabrics"][k],
                                  appearance["uv"][k], roughness=0.6 if k == 0 else 0.8)]
            flat = [_flat_primitive(pyrender, layer.vertices, layer.faces)]
            if k == 0 and hair is not None:  # the hair is drawn with the body
                lit.append(_lit_primitive(pyrender, hair["vertices"], hair["faces"], hair["rgb"], roughness=0.5))
                flat.append(_flat_primitive(pyrender, hair["vertices"], hair["faces"]))
                self.hair = self.scene.add(pyrender.Mesh([_flat_primitive(pyrender, hair["vertices"], hair["faces"])]))
            self.lit.append(self.scene.add(pyrender.Mesh(lit)))
            self.flat.append(self.scene.add(pyrender.Mesh(flat)))
        camera = pyrender.OrthographicCamera(xmag=self.half, ymag=self.half, znear=self.near, zfar=self.far)
        self.camera = self.scene.add(camera)
        rig = appearance["lights"]
        for light in rig["lights"]:
            self.scene.add(pyrender.DirectionalLight(color=np.asarray(light["rgb"]), intensity=light["intensity"]),
                           pose=_light_pose(light["direction"]))
        self.ambient = np.asarray(rig["ambient"], dtype=float)
        self.renderer = offscreen_renderer(self.size, self.size)
        pixel = (np.arange(self.size) + 0.5) / self.size * 2 - 1  # pixel centres in [-1, 1]
        self.x_cam = pixel * self.half  # (W,) camera x of each column
        self.y_cam = -pixel * self.half  # (H,) camera y of each row

    def show(self, nodes):
        for node in self.lit + self.flat + ([self.hair] if self.hair is not None else []):
            node.mesh.is_visible = node in nodes

    def render(self, pose, flags=None, samples=0):
        """One image; ``samples`` per pixel: 0 is one at the pixel centre (geometry passes),
        4 anti-aliases (the RGB image): :func:`lgnprep.render.gl.set_samples`."""
        from lgnprep.render.gl import set_samples

        set_samples(self.renderer, samples)
        self.scene.set_pose(self.camera, pose)
        if flags is None:
            return self.renderer.render(self.scene)
        return self.renderer.render(self.scene, flags=flags)

    def back_pose(self, pose):
        """The opposite camera: it sees the far side; its images are mirrored left-right."""
        back = pose.copy()
        back[:3, 0], back[:3, 2] = -pose[:3, 0], -pose[:3, 2]
        back[:3, 3] = self.center - self.distance * pose[:3, 2]
        return back

    def close(self):
        self.renderer.delete()

    # ---------------------------------------------------------------- passes of one view

    def depth_pass(self, pose):
        """Per layer alone, front and back depth (distance from this camera, ``(L, H, W)``), and
        where its wireframe is drawn (``(L, H, W)`` bool: lines are rasterized even where the
        cloth is seen edge-on, thinner than a pixel, and no filled triangle covers a pixel).

        Rendered with the double-sided flat material, not ``DEPTH_ONLY``: pyrender's depth-only
        mode ignores materials and culls back faces, so it loses the inside of an open garment
        seen through its openings (the inner wall of a sleeve in a diagonal view).
        """
        flags = self.pyrender.RenderFlags.FLAT
        back_pose = self.back_pose(pose)
        front, back, edges = [], [], []
        for node in self.flat:
            self.show([node])
            front.append(_linear_depth(self.render(pose, flags)[1], self.near, self.far))
            edges.append(self.render(pose, flags | self.pyrender.RenderFlags.ALL_WIREFRAME)[1] > 0)
            mirrored = _linear_depth(self.render(back_pose, flags)[1], self.near, self.far)[:, ::-1]
            back.append(2 * self.distance - mirrored)
        return np.stack(front), np.stack(back), np.stack(edges)

    def indicator_pass(self, pose, front, back, complete, fields):
        """Each garment's GIF at the midpoint of its front and back surface on every pixel's ray."""
        right, up, back_axis, eye = pose[:3, 0], pose[:3, 1], pose[:3, 2], pose[:3, 3]
        indicator = np.zeros_like(complete)
        indicator[0] = complete[0]
        for index in range(1, len(self.layers)):
            inside = complete[index] & np.isfinite(back[index])
            if not inside.any():
                continue
            rows, cols = np.nonzero(inside)
            middle = (front[index][rows, cols] + back[index][rows, cols]) / 2
            points = (eye[None] + self.x_cam[cols, None] * right + self.y_cam[rows, None] * up
                      - middle[:, None] * back_axis)
            indicator[index][rows, cols] = fields[index].gif(points) == 1
        return indicator

    def normal_pass(self, pose, silhouette):
        """Front and back camera-space normal maps, uint8 encoded."""
        flags = self.pyrender.RenderFlags.FLAT
        rotation = np.stack([pose[:3, 0], pose[:3, 1], pose[:3, 2]])  # world -> camera
        self.show(self.flat)
        colour, _ = self.render(pose, flags)
        colour_back, _ = self.render(self.back_pose(pose), flags)
        return (_camera_normals(colour, rotation, silhouette),
                _camera_normals(colour_back[:, ::-1], rotation, silhouette))

    def hair_pass(self, pose, body_front):
        """Where the hair is the body's nearest surface: ``(H, W)`` bool."""
        if self.hair is None:
            return np.zeros(body_front.shape, bool)
        self.show([self.hair])
        hair = _linear_depth(self.render(pose, self.pyrender.RenderFlags.FLAT)[1], self.near, self.far)
        return np.isfinite(hair) & (hair <= body_front + 1e-6)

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
        """Lit render: textures, the outfit's lights fixed in the world, its ambient light; one
        sample per pixel centre unless the config asks to anti-alias."""
        self.show(self.lit)
        self.scene.ambient_light = self.ambient
        rgb, _ = self.render(pose, samples=self.rgb_samples)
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
            front, back, edges = scene.depth_pass(pose)
            covered = np.isfinite(front)
            nearest = np.argmin(np.where(covered, front, np.inf), axis=0)
            silhouette = covered.any(axis=0)
            visible = covered & (np.arange(len(layers))[:, None, None] == nearest[None]) & silhouette[None]
            out["mask_complete"][v], out["mask_visible"][v] = covered | edges, visible
            out["depth"][v] = np.where(silhouette, front.min(axis=0) - scene.distance, np.inf)
            tick("depth", start)
            start = time.perf_counter()
            out["mask_indicator"][v] = scene.indicator_pass(pose, front, back, covered, fields)
            out["mask_indicator"][v, 0] = out["mask_complete"][v, 0]  # the body's GIF is 1 everywhere
            tick("indicator", start)
            start = time.perf_counter()
            out["normal_front"][v], out["normal_back"][v] = scene.normal_pass(pose, silhouette)
            tick("normals", start)
            start = time.perf_counter()
            hair = scene.hair_pass(pose, front[0])
            tick("hair", start)
            out["segmentation"][v] = scene.segmentation(nearest, silhouette, visible, hair)
            start = time.perf_counter()
            out["rgb"][v] = scene.rgb_pass(pose, silhouette)
            tick("rgb", start)
    finally:
        scene.close()
    return {"meta": meta, "layer_names": [l.name for l in layers],
            "layer_categories": [l.category for l in layers], **out}


def _camera_normals(colour, rotation, mask):
    """Decode world normals from a FLAT render, rotate them into the camera frame, re-encode."""
    world = colour[..., :3].astype(np.float64) / 127.5 - 1.0
    camera = world @ rotation.T
    camera /= np.maximum(np.linalg.norm(camera, axis=-1, keepdims=True), 1e-12)
    encoded = np.clip(np.round((camera + 1) * 127.5), 0, 255).astype(np.uint8)
    return np.where(mask[..., None], encoded, 0)


def decode_normals(encoded):
    """``uint8`` normal map -> float normals (zero outside the silhouette)."""
    normals = encoded.astype(np.float64) / 127.5 - 1.0
    return np.where((encoded > 0).any(axis=-1, keepdims=True), normals, 0.0)
