"""``lgnprep render-views`` on analytic outfits (sphere body, open tube garments)."""

import numpy as np
import pytest
import scipy.ndimage

from lgnprep.errors import LgnprepError
from lgnprep.geometry.shapes import sphere
from tests.reference import sleeve_outfit_layers, write_outfit

pytest.importorskip("pyrender", reason="rendering needs pyrender (pip install -e '.[test]')")

from lgnprep.config import RenderViewsConfig  # noqa: E402
from lgnprep.render.views import LABELS, decode_normals, render_outfit  # noqa: E402

SIZE = 96
RADIUS = 0.3


@pytest.fixture(scope="module")
def ball(tmp_path_factory):
    root = tmp_path_factory.mktemp("ball")
    return write_outfit(root, "o0000_rest", [("body", *sphere(RADIUS, 5))])


@pytest.fixture(scope="module")
def layered(tmp_path_factory):
    """A sphere in a sleeve-like open tube (shirt) under a shorter wider one (coat), off-centre."""
    root = tmp_path_factory.mktemp("layered")
    write_outfit(root, "o0000_rest", sleeve_outfit_layers())
    return root


@pytest.fixture(scope="module")
def layered_views(layered):
    return render_outfit(layered / "o0000_rest", RenderViewsConfig(views=4, size=SIZE), seed=3)


def _pixel_centres(calib, size):
    """World points of the pixel centres on the centre plane, and the camera axes."""
    inverse = np.linalg.inv(calib.astype(np.float64))
    grid = (np.arange(size) + 0.5) / size * 2 - 1
    x, y = np.meshgrid(grid, grid)  # row i -> y, column j -> x
    homogeneous = np.stack([x, y, np.zeros_like(x), np.ones_like(x)], axis=-1)
    return homogeneous @ inverse.T


def test_sphere_normals_and_depth_match_the_analytic_ones(ball):
    views = render_outfit(ball, RenderViewsConfig(views=2, size=SIZE), seed=0)
    for v in range(2):
        calib = views["calib"][v].astype(np.float64)
        half = 1.0 / np.linalg.norm(calib[0, :3])
        centre_plane = _pixel_centres(calib, SIZE)[..., :3]
        right, up = calib[0, :3] * half, -calib[1, :3] * half
        x = centre_plane @ right  # sphere centred at the origin
        y = centre_plane @ up
        rho = np.hypot(x, y) / RADIUS
        inside = rho < 0.9
        silhouette = np.isfinite(views["depth"][v])  # where a surface was rasterized
        # one sample at each pixel centre (lgnprep.render.gl.set_samples): the silhouette is the
        # sphere's polygon (inside the true sphere) seen along the pixel-centre rays
        assert silhouette[rho < 0.99].all() and not silhouette[rho > 1.0].any()
        complete = views["mask_complete"][v, 0]  # that, and the wireframe's pixels: at most a pixel more
        assert (complete >= silhouette).all() and not complete[rho > 1.05].any()
        z = np.sqrt(np.clip(1 - rho ** 2, 0, None))
        expected_front = np.stack([x / RADIUS, y / RADIUS, z], axis=-1)
        expected_back = expected_front * [1, 1, -1]
        front, back = decode_normals(views["normal_front"][v]), decode_normals(views["normal_back"][v])
        assert np.abs(front[inside] - expected_front[inside]).max() < 0.04
        assert np.abs(back[inside] - expected_back[inside]).max() < 0.04
        lengths = np.linalg.norm(front[silhouette], axis=-1)
        assert np.abs(lengths - 1).max() < 0.01
        # depth: z grows away from the camera, 0 at the centre plane: the front cap is at -R sqrt(1-rho^2),
        # sampled at the pixel centre: off only by the polygon's chord error and the 24-bit depth buffer
        bound = 1e-3
        assert (np.abs(views["depth"][v] + RADIUS * z) <= bound)[inside].all()
        assert np.isinf(views["depth"][v][~silhouette]).all()


def test_masks_are_consistent(layered_views):
    views = layered_views
    complete, visible = views["mask_complete"], views["mask_visible"]
    assert not (visible & ~complete).any()  # visible within complete
    silhouette = np.isfinite(views["depth"])
    assert np.array_equal(visible.any(axis=1), silhouette)  # the union of visible masks
    assert (visible.sum(axis=1) <= 1).all()
    assert complete[:, 0].any() and not visible[:, 0].any()  # the body is hidden by the tubes
    labels = views["segmentation"]
    for k, category in enumerate(["body", "shirt", "coat"]):
        expected = {LABELS["skin"], LABELS["face"]} if k == 0 else {LABELS[category]}
        assert set(np.unique(labels[visible[:, k]])) <= expected
    assert (labels[~silhouette] == 0).all()
    rgb_background = views["rgb"][~silhouette]
    assert (rgb_background == 0).all() and views["rgb"][silhouette].max() > 50


def test_indicator_masks_follow_the_gif(layered_views):
    """The shirt tube is long and narrow: its middle is GIF 1 seen from the side, its ends 0."""
    views = layered_views
    indicator, complete = views["mask_indicator"], views["mask_complete"]
    assert np.array_equal(indicator[:, 0], complete[:, 0])
    assert not (indicator & ~complete).any()
    shirt = indicator[:, 1]
    assert 0.4 < shirt.sum() / complete[:, 1].sum() < 0.99
    rows = np.nonzero(shirt[0].any(axis=1))[0]
    all_rows = np.nonzero(complete[0, 1].any(axis=1))[0]
    assert rows.min() > all_rows.min() and rows.max() < all_rows.max()  # plugs at both openings


def test_surface_points_project_into_their_masks_at_the_stored_depth(layered, layered_views):
    from lgnprep.geometry.sampling import area_sample
    from lgnprep.outfits.folder import load_outfit

    views = layered_views
    _, layers = load_outfit(layered / "o0000_rest")
    rng = np.random.default_rng(0)
    for v in range(len(views["calib"])):
        calib = views["calib"][v].astype(np.float64)
        half = 1.0 / np.linalg.norm(calib[0, :3])
        pixel = 2 * half / SIZE
        for k, layer in enumerate(layers):
            points, _ = area_sample(layer.vertices, layer.faces, 20000, rng)
            projected = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ calib.T
            col = np.floor((projected[:, 0] + 1) * SIZE / 2).astype(int)
            row = np.floor((projected[:, 1] + 1) * SIZE / 2).astype(int)
            # a pixel is covered when its (multisample) sample point is: a point near the silhouette
            # may fall in a boundary pixel whose sample is off the surface, so allow one pixel
            mask = views["mask_complete"][v, k]
            grown = scipy.ndimage.binary_dilation(mask, np.ones((3, 3), bool))
            assert grown[row, col].mean() >= 0.995
            assert mask[row, col].mean() >= 0.85
            # nothing lies in front of the stored depth (nearest surface), within a pixel's reach
            nearest = scipy.ndimage.minimum_filter(views["depth"][v], size=3, mode="constant", cval=np.inf)
            assert (projected[:, 2] < nearest[row, col] - 2 * pixel).mean() < 0.005
            here = views["mask_visible"][v, k][row, col]
            front = np.full((SIZE, SIZE), np.inf)
            np.minimum.at(front, (row[here], col[here]), projected[here, 2])
            seen = np.isfinite(front)
            assert seen.any() == (k > 0)  # the body is hidden inside the tubes
            if seen.any():
                assert np.median(np.abs(front[seen] - views["depth"][v][seen])) < pixel


def test_same_seed_same_views(layered):
    a = render_outfit(layered / "o0000_rest", RenderViewsConfig(views=2, size=48), seed=5)
    b = render_outfit(layered / "o0000_rest", RenderViewsConfig(views=2, size=48), seed=5)
    c = render_outfit(layered / "o0000_rest", RenderViewsConfig(views=2, size=48), seed=6)
    for key in ("rgb", "normal_front", "normal_back", "segmentation", "mask_indicator", "depth", "calib"):
        assert np.array_equal(a[key], b[key]), key
    assert not np.array_equal(a["rgb"], c["rgb"])  # colours and light vary with the seed
    assert np.array_equal(a["mask_visible"], c["mask_visible"])


def test_view_shards_resume_and_workers_agree(layered, tmp_path):
    from lgnprep.io.shards import read_outfit
    from lgnprep.render.stage import render_views
    from lgnprep.render.views import DATASETS
    from lgnprep.run.stage import RunnerOptions

    config = {"views": 2, "size": 48}
    serial, pool = tmp_path / "serial", tmp_path / "pool"
    render_views(layered, serial, seed=1, config=config, png=tmp_path / "png", log=lambda m: None)
    render_views(layered, pool, seed=1, config=config, runner=RunnerOptions(workers=2), log=lambda m: None)
    a = read_outfit(serial / "views-00000-of-00001.h5", "o0000_rest", DATASETS, "views/")
    b = read_outfit(pool / "views-00000-of-00001.h5", "o0000_rest", DATASETS, "views/")
    for key in DATASETS:
        assert np.array_equal(a[key], b[key]), key
    assert a["rgb"].shape == (2, 48, 48, 3) and a["mask_complete"].shape == (2, 3, 48, 48)
    assert (tmp_path / "png" / "o0000_rest" / "00.pgn.png").exists()
    lines = []
    render_views(layered, serial, seed=1, config=config, log=lines.append)
    assert "0 to write, 1 complete (skipped)" in lines[0]


def test_missing_gl_stack_says_what_to_install(monkeypatch):
    from lgnprep.render import gl

    monkeypatch.delenv("PYOPENGL_PLATFORM", raising=False)
    monkeypatch.setattr(gl.ctypes.util, "find_library", lambda name: None)
    with pytest.raises(LgnprepError, match="apt-get install libegl1"):
        gl.choose_platform()


def test_complete_masks_hold_a_sleeve_seen_through_its_openings(tmp_path):
    """A sleeve-like open tube (tilted off the horizontal): from the diagonal views the camera
    looks into its openings, onto the inside of the cloth. Every surface sample projects into the
    layer's complete mask, one pixel allowed, in all 8 views."""
    from lgnprep.geometry.sampling import area_sample
    from lgnprep.geometry.shapes import open_tube

    v, f = open_tube(0.08, 0.5, 48, 12)
    tilt, turn = np.radians(20.0), np.radians(10.0)
    rotation = (np.array([[np.cos(turn), 0, np.sin(turn)], [0, 1, 0], [-np.sin(turn), 0, np.cos(turn)]])
                @ np.array([[np.cos(tilt), -np.sin(tilt), 0], [np.sin(tilt), np.cos(tilt), 0], [0, 0, 1]])
                @ np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1]]))  # the tube's axis from +Y to about +X
    v = v @ rotation.T
    write_outfit(tmp_path, "o0000_rest", [("body", *sphere(0.05, 3)), ("shirt", v, f)])
    views = render_outfit(tmp_path / "o0000_rest", RenderViewsConfig(views=8, size=SIZE), seed=0)
    points, _ = area_sample(v, f, 20000, np.random.default_rng(0))
    for k in range(8):
        projected = np.concatenate([points, np.ones((len(points), 1))], axis=1) @ views["calib"][k].astype(float).T
        col = np.floor((projected[:, 0] + 1) * SIZE / 2).astype(int)
        row = np.floor((projected[:, 1] + 1) * SIZE / 2).astype(int)
        grown = scipy.ndimage.binary_dilation(views["mask_complete"][k, 1], np.ones((3, 3), bool))
        assert grown[row, col].all(), (k, 1 - grown[row, col].mean())


def _gl_layer_depths(layers, config):
    """The reference: OpenGL (pyrender, one sample per pixel centre) renders of each layer alone,
    double-sided, from every camera: its front depth and where its wireframe is drawn."""
    from lgnprep.render.gl import offscreen_renderer, pyrender_module, set_samples
    from lgnprep.render.views import cameras, fit_frame

    pyrender = pyrender_module()
    center, half = fit_frame(layers, config.margin)
    views, distance = cameras(center, half, config.views)
    near, far = distance - 2 * half, distance + 2 * half
    renderer = offscreen_renderer(config.size, config.size)
    set_samples(renderer, 0)
    front, wire = np.zeros((2, len(views), len(layers), config.size, config.size))
    try:
        for k, layer in enumerate(layers):
            scene = pyrender.Scene()
            material = pyrender.MetallicRoughnessMaterial(doubleSided=True)
            scene.add(pyrender.Mesh([pyrender.Primitive(positions=layer.vertices.astype(np.float32),
                                                        indices=layer.faces.astype(np.uint32), material=material)]))
            camera = scene.add(pyrender.OrthographicCamera(xmag=half, ymag=half, znear=near, zfar=far))
            for v, (_, pose, _) in enumerate(views):
                scene.set_pose(camera, pose)
                raw = renderer.render(scene, flags=pyrender.RenderFlags.FLAT)[1]
                # pyrender linearizes every depth buffer with the perspective formula: undo it
                z_ndc = (far + near - 2.0 * near * far / np.where(raw > 0, raw, 1.0)) / (far - near)
                front[v, k] = np.where(raw > 0, near + (z_ndc + 1.0) / 2.0 * (far - near), np.inf)
                wire[v, k] = renderer.render(scene, flags=pyrender.RenderFlags.FLAT
                                             | pyrender.RenderFlags.ALL_WIREFRAME)[1] > 0
    finally:
        renderer.delete()
    return front, wire.astype(bool), distance


def test_the_rasterised_passes_agree_with_opengl(layered, layered_views):
    """The CPU rasteriser samples the camera model's rays exactly; OpenGL (float32 vertices, a
    24-bit depth buffer, its own edge rules) at one sample per pixel centre is the reference:
    coverage equal but at a few edge pixels, depths within 1e-5 m (docs/shards.md)."""
    from lgnprep.outfits.folder import load_outfit

    _, layers = load_outfit(layered / "o0000_rest")
    config = RenderViewsConfig(views=4, size=SIZE)
    front, wire, distance = _gl_layer_depths(layers, config)
    views = layered_views
    covered = np.isfinite(front)
    gl_complete = covered | wire
    differ = (gl_complete != views["mask_complete"]).mean()
    assert differ < 1e-3, differ  # measured here (llvmpipe): 0
    silhouette = covered.any(axis=1)
    assert (silhouette != np.isfinite(views["depth"])).mean() < 1e-3
    both = silhouette & np.isfinite(views["depth"])
    gap = np.abs(front.min(axis=1)[both] - distance - views["depth"][both])
    assert np.quantile(gap, 0.999) < 1e-5 and np.median(gap) < 1e-6, (np.quantile(gap, 0.999), np.median(gap))


def test_meshes_are_drawn_and_lights_summed_in_the_order_they_were_added():
    """pyrender keeps them in sets: the draw order of meshes and the summing order of lights
    followed memory addresses, and depth ties and rounding changed the RGB image between
    identical runs. Eight of each, added in a known order, come back in that order."""
    from lgnprep.render.gl import pyrender_module
    from lgnprep.render.views import _ordered_scene

    pyrender = pyrender_module()
    v, f = sphere(0.1, 1)
    scene = _ordered_scene(pyrender)
    meshes = [pyrender.Mesh([pyrender.Primitive(positions=(v + k).astype(np.float32), indices=f.astype(np.uint32))])
              for k in range(8)]
    lights = [pyrender.DirectionalLight(intensity=float(k + 1)) for k in range(8)]
    for mesh, light in zip(meshes, lights):
        scene.add(light)
        scene.add(mesh)
    scene.add(pyrender.OrthographicCamera(xmag=1.0, ymag=1.0))  # the draw order sorts by distance from it
    assert [node.mesh for node in scene.mesh_nodes] == meshes
    assert [node.light for node in scene.light_nodes] == lights
    assert [node.mesh for node in pyrender.Renderer._sorted_mesh_nodes(None, scene)] == meshes


def test_indicator_masks_match_a_ray_cast_reference(layered, layered_views):
    """Each garment's indicator, against its definition computed independently: trimesh's ray
    casts give the layer's front and back on every pixel's ray, exact winding numbers the GIF
    at 4 points from 5 mm before the front to the back, the majority decides. Compared away from
    the layer's outline, where the reference's and the rasteriser's hits agree."""
    import igl
    import trimesh

    from lgnprep.conventions import GIF_DELTA, W_H
    from lgnprep.geometry.gif import gif
    from lgnprep.outfits.folder import load_outfit

    _, layers = load_outfit(layered / "o0000_rest")
    views = layered_views
    for v in range(len(views["calib"])):
        calib = views["calib"][v].astype(np.float64)
        half = 1.0 / np.linalg.norm(calib[0, :3])
        centres = _pixel_centres(calib, SIZE)[..., :3].reshape(-1, 3)
        towards = -calib[2, :3]  # the camera's viewing direction (depth grows along it)
        towards = towards / np.linalg.norm(towards)
        origins = centres - 4 * half * towards
        for k in range(1, len(layers)):
            mesh = trimesh.Trimesh(layers[k].vertices, layers[k].faces, process=False)
            where, ray, _ = mesh.ray.intersects_location(origins, np.tile(towards, (len(origins), 1)),
                                                         multiple_hits=True)
            depth = (where - origins[ray]) @ towards
            front = np.full(len(origins), np.inf)
            back = np.full(len(origins), -np.inf)
            np.minimum.at(front, ray, depth)
            np.maximum.at(back, ray, depth)
            complete = views["mask_complete"][v, k]
            core = scipy.ndimage.binary_erosion(complete, np.ones((3, 3), bool), iterations=2).ravel()
            hit = np.isfinite(front) & core
            start = front[hit] - 0.005
            votes = np.zeros(hit.sum(), int)
            for step in (np.arange(4) + 0.5) / 4:
                points = origins[hit] + (start + step * (back[hit] - start))[:, None] * towards
                winding = igl.winding_number(layers[k].vertices, layers[k].faces, points)
                votes += gif(np.asarray(winding), W_H, GIF_DELTA) == 1
            expected = 2 * votes >= 4
            agree = views["mask_indicator"][v, k].ravel()[hit] == expected
            assert agree.mean() > 0.99, (v, k, agree.mean())


def test_indicator_masks_have_no_specks(layered):
    """At 192 px: no piece of an indicator mask or of its complement under 4 pixels away from
    the layer's outline, and a half-pixel shift of the camera flips few more pixels than the
    layer's own outline moves."""
    from lgnprep.outfits.folder import load_outfit
    from lgnprep.render.views import fit_frame

    size = 192
    folder = layered / "o0000_rest"
    _, layers = load_outfit(folder)
    config = RenderViewsConfig(views=4, size=size)
    centre, half = fit_frame(layers, config.margin)
    a = render_outfit(folder, config, seed=0, frame=(centre, half))
    b = render_outfit(folder, config, seed=0, frame=(centre + [0.0, half / size, 0.0], half))
    eight = np.ones((3, 3), bool)
    for v in range(4):
        for k in range(1, len(layers)):
            indicator, complete = a["mask_indicator"][v, k], a["mask_complete"][v, k]
            core = scipy.ndimage.binary_erosion(complete, eight, iterations=2)
            for piece in (indicator, complete & ~indicator):
                labels, _ = scipy.ndimage.label(piece, eight)
                sizes = np.bincount(labels.ravel())
                small = np.setdiff1d(np.flatnonzero(sizes < 4), np.unique(labels[~core]))
                assert len(small) == 0, (v, k)
            union = complete | b["mask_complete"][v, k]
            flips = (indicator ^ b["mask_indicator"][v, k]).sum() / union.sum()
            outline = (complete ^ b["mask_complete"][v, k]).sum() / union.sum()
            assert flips <= 2.5 * outline + 0.01, (v, k, flips, outline)


def test_the_gallery_renders_the_shards_front_view_again_at_its_own_size(layered, layered_views, tmp_path):
    from PIL import Image

    from lgnprep.render.stage import GALLERY_SIZE, gallery_strip, label_image

    config = RenderViewsConfig(views=4, size=SIZE)
    path = gallery_strip(layered / "o0000_rest", tmp_path / "same.png", config, seed=3, size=SIZE)
    strip = np.asarray(Image.open(path))
    panels = [layered_views["rgb"][0], layered_views["normal_front"][0], label_image(layered_views["segmentation"][0])]
    for k, panel in enumerate(panels):  # at the shards' size: the shards' own pixels
        assert np.array_equal(strip[:, k * (SIZE + 4):k * (SIZE + 4) + SIZE], panel)
    large = np.asarray(Image.open(gallery_strip(layered / "o0000_rest", tmp_path / "large.png", config, seed=3)))
    assert large.shape == (GALLERY_SIZE, 3 * GALLERY_SIZE + 2 * 4, 3) and GALLERY_SIZE == 512
