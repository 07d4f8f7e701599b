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
  the layer's front and back surfaces; ``mask_complete`` = front depth found;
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

from dataclasses import asdict, dataclass

import numpy as np

from lgnprep.errors import LgnprepError

#: Segmentation labels (PGN-style, one per garment category plus body regions).
LABELS = {"background": 0, "skin": 1, "face": 2, "shirt": 3, "pant": 4, "coat": 5, "skirt": 6, "dress": 7}
#: PNG colours (RGB) of the labels; garment colours are the official LGN ones (given there as BGR).
LABEL_RGB = {
    0: (0, 0, 0), 1: (220, 180, 150), 2: (255, 220, 190),
    3: (145, 65, 0), 4: (65, 0, 65), 5: (0, 145, 65), 6: (145, 0, 65), 7: (65, 65, 145),
}
DATASETS = ("rgb", "normal_front", "normal_back", "segmentation", "mask_complete", "mask_visible",
            "mask_indicator", "depth", "calib", "azimuth_deg")
HEAD_FRACTION = 0.125


@dataclass(frozen=True)
class RenderConfig:
    views: int = 8
    size: int = 512
    margin: float = 0.05  # fraction of the half-extent left around the outfit
    colour_jitter: float = 0.15
    light_jitter_deg: float = 25.0

    def as_dict(self):
        return asdict(self)

    @classmethod
    def from_dict(cls, data):
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise LgnprepError(f"render config: unknown keys {', '.join(sorted(unknown))}")
        return cls(**data)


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


def render_outfit(folder, config=RenderConfig(), seed=0, timings=None):
    """Every view of one outfit as a dict of arrays (``DATASETS``)."""
    import time

    import trimesh

    from lgnprep.fields.sample import load_outfit
    from lgnprep.geometry.garment import GarmentField as Field
    from lgnprep.outfits.combine import CATEGORY_RGB
    from lgnprep.render.gl import offscreen_renderer, pyrender_module

    timings = {} if timings is None else timings
    start = time.perf_counter()
    meta, layers = load_outfit(folder)
    pyrender = pyrender_module()
    rng = np.random.default_rng(seed)
    everything = np.concatenate([l.vertices for l in layers])
    low, high = everything.min(axis=0), everything.max(axis=0)
    center = (low + high) / 2
    radius_xz = np.linalg.norm((everything - center)[:, [0, 2]], axis=1).max()
    half = max((high[1] - low[1]) / 2, radius_xz) * (1 + config.margin)
    views, distance = cameras(center, half, config.views)
    near, far = distance - 2 * half, distance + 2 * half
    size = config.size

    scene = pyrender.Scene(bg_color=[0.0, 0.0, 0.0, 0.0], ambient_light=[0.0, 0.0, 0.0])
    lit, normal_nodes, depth_nodes = [], [], []
    body_top, body_bottom = layers[0].vertices[:, 1].max(), layers[0].vertices[:, 1].min()
    head_from = body_top - HEAD_FRACTION * (body_top - body_bottom)  # world height of the chin
    for index, layer in enumerate(layers):
        mesh = trimesh.Trimesh(layer.vertices, layer.faces, process=False)
        normals = np.asarray(mesh.vertex_normals)
        base = (0.86, 0.68, 0.55) if index == 0 else CATEGORY_RGB[layer.category]
        colour = _jitter(np.asarray(base, dtype=float), rng, config.colour_jitter)
        material = pyrender.MetallicRoughnessMaterial(baseColorFactor=[*colour, 1.0], metallicFactor=0.0,
                                                      roughnessFactor=0.8, doubleSided=True)
        lit.append(scene.add(pyrender.Mesh.from_trimesh(mesh, material=material, smooth=True)))
        encoded = np.concatenate([(normals + 1) / 2, np.ones((len(normals), 1))], axis=1).astype(np.float32)
        flat = pyrender.Primitive(positions=layer.vertices.astype(np.float32), normals=normals.astype(np.float32),
                                  color_0=encoded, indices=layer.faces.astype(np.uint32),
                                  material=pyrender.MetallicRoughnessMaterial(doubleSided=True))
        normal_nodes.append(scene.add(pyrender.Mesh([flat])))
        depth_nodes.append(normal_nodes[-1])
    camera = pyrender.OrthographicCamera(xmag=half, ymag=half, znear=near, zfar=far)
    camera_node = scene.add(camera)
    light = pyrender.DirectionalLight(color=np.ones(3), intensity=3.0)
    light_node = scene.add(light)
    renderer = offscreen_renderer(size, size)
    flags = pyrender.RenderFlags
    fields = [None] + [Field(l.vertices, l.faces) for l in layers[1:]]
    timings["setup"] = timings.get("setup", 0.0) + time.perf_counter() - start

    n_layers, n_views = len(layers), len(views)
    out = {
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
    pixel = (np.arange(size) + 0.5) / size * 2 - 1  # pixel centres in [-1, 1]
    x_cam = pixel[None, :] * half
    y_cam = -pixel[:, None] * half

    def show(nodes):
        for node in lit + normal_nodes:
            node.mesh.is_visible = node in nodes

    try:
        for v, (angle, pose, calib) in enumerate(views):
            out["calib"][v], out["azimuth_deg"][v] = calib, angle
            back_pose = pose.copy()
            back_pose[:3, 0], back_pose[:3, 2] = -pose[:3, 0], -pose[:3, 2]
            back_pose[:3, 3] = center - distance * pose[:3, 2]
            front_depths, back_depths = [], []
            start = time.perf_counter()
            for node in depth_nodes:
                show([node])
                scene.set_pose(camera_node, pose)
                front_depths.append(_linear_depth(renderer.render(scene, flags=flags.DEPTH_ONLY), near, far))
                scene.set_pose(camera_node, back_pose)
                back = _linear_depth(renderer.render(scene, flags=flags.DEPTH_ONLY), near, far)[:, ::-1]
                back_depths.append(2 * distance - back)  # distance from the front camera
            front = np.stack(front_depths)  # (L, H, W)
            complete = np.isfinite(front)
            nearest = np.argmin(np.where(complete, front, np.inf), axis=0)
            silhouette = complete.any(axis=0)
            visible = complete & (np.arange(n_layers)[:, None, None] == nearest[None]) & silhouette[None]
            out["mask_complete"][v], out["mask_visible"][v] = complete, visible
            depth = np.where(silhouette, front.min(axis=0) - distance, np.inf)
            out["depth"][v] = depth
            timings["depth"] = timings.get("depth", 0.0) + time.perf_counter() - start

            start = time.perf_counter()
            right, up, back_axis = pose[:3, 0], pose[:3, 1], pose[:3, 2]
            eye = pose[:3, 3]
            out["mask_indicator"][v, 0] = complete[0]
            for index in range(1, n_layers):
                inside = complete[index] & np.isfinite(back_depths[index])
                if not inside.any():
                    continue
                rows, cols = np.nonzero(inside)
                middle = (front[index][rows, cols] + back_depths[index][rows, cols]) / 2
                points = (eye[None] + x_cam[0, cols, None] * right + y_cam[rows, 0, None] * up
                          - middle[:, None] * back_axis)
                out["mask_indicator"][v, index][rows, cols] = fields[index].gif(points) == 1
            timings["indicator"] = timings.get("indicator", 0.0) + time.perf_counter() - start

            start = time.perf_counter()
            rotation = np.stack([right, up, back_axis])  # world -> camera
            show(normal_nodes)
            scene.set_pose(camera_node, pose)
            colour, _ = renderer.render(scene, flags=flags.FLAT)
            out["normal_front"][v] = _camera_normals(colour, rotation, silhouette)
            scene.set_pose(camera_node, back_pose)
            colour_back, _ = renderer.render(scene, flags=flags.FLAT)
            out["normal_back"][v] = _camera_normals(colour_back[:, ::-1], rotation, silhouette)
            timings["normals"] = timings.get("normals", 0.0) + time.perf_counter() - start

            labels = np.array([LABELS[l.category] if i else LABELS["skin"] for i, l in enumerate(layers)], np.uint8)
            segmentation = np.where(silhouette, labels[nearest], 0).astype(np.uint8)
            head = (center[1] + y_cam[:, 0] > head_from)[:, None]  # orthographic: row = height
            segmentation[visible[0] & head] = LABELS["face"]
            out["segmentation"][v] = segmentation

            start = time.perf_counter()
            show(lit)
            t = rng.uniform(-1.0, 1.0, 2) * np.radians(config.light_jitter_deg)
            tilt = np.array([[1, 0, 0], [0, np.cos(t[0]), -np.sin(t[0])], [0, np.sin(t[0]), np.cos(t[0])]])
            turn = np.array([[np.cos(t[1]), 0, np.sin(t[1])], [0, 1, 0], [-np.sin(t[1]), 0, np.cos(t[1])]])
            light_pose = pose.copy()
            light_pose[:3, :3] = pose[:3, :3] @ turn @ tilt
            scene.set_pose(light_node, light_pose)
            scene.ambient_light = np.full(3, rng.uniform(0.15, 0.35))
            scene.set_pose(camera_node, pose)
            rgb, _ = renderer.render(scene)
            out["rgb"][v] = np.where(silhouette[..., None], rgb[..., :3], 0)
            timings["rgb"] = timings.get("rgb", 0.0) + time.perf_counter() - start
    finally:
        renderer.delete()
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
