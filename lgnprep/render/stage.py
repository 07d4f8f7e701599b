"""``lgnprep render-views``: outfits -> HDF5 view shards (the shard runner of
:mod:`lgnprep.run.stage`), optionally PNG files too. This module declares the stage."""

from pathlib import Path

import numpy as np

from lgnprep.categories import LABEL_RGB
from lgnprep.config import RenderViewsConfig
from lgnprep.io.atomic import atomic_path, write_png
from lgnprep.io.shards import outfit_ids, read_outfit
from lgnprep.outfits.folder import list_outfits
from lgnprep.render.views import DATASETS, render_outfit
from lgnprep.run.lock import out_lock
from lgnprep.run.stage import RunnerOptions, ShardStage, run_stage, section

VIEWS = ShardStage(name="views", config_class=RenderViewsConfig, work=render_outfit, datasets=DATASETS,
                   prefix="views/")


def render_views(outfits, out, config=None, runner=None, seed=0, png=None, log=print):
    """Render every outfit folder under ``outfits`` into view shards under ``out`` (and PNGs
    under ``png``); returns the task reports. ``config``: the
    :class:`~lgnprep.config.RenderViewsConfig` (a mapping is read into one; None: the
    defaults); ``runner``: the :class:`~lgnprep.run.stage.RunnerOptions` (None: serial). A second
    run into the same ``out`` at once is refused (:func:`lgnprep.run.lock.out_lock`)."""
    config = section(config, RenderViewsConfig)  # first: a bad config is told before the outfits are read
    folders = list_outfits(outfits)
    with out_lock(out, "lgnprep render-views", log, name=VIEWS.name):
        reports = run_stage(VIEWS, folders, out, config, runner or RunnerOptions(), seed, source=outfits, log=log)
        if png:
            for path in sorted(Path(out).glob("views-*.h5")):
                export_png(path, png)
            log(f"wrote PNGs under {png}")
    return reports


def read_views(shard, outfit_id):
    """Every view dataset of one outfit of a view shard."""
    return read_outfit(shard, outfit_id, DATASETS, VIEWS.prefix)


def label_image(segmentation):
    """Segmentation labels -> RGB (the official LGN colours for garments)."""
    palette = np.zeros((256, 3), np.uint8)
    for label, rgb in LABEL_RGB.items():
        palette[label] = rgb
    return palette[segmentation]


def export_png(shard, folder):
    """Per outfit and view: ``<id>/<view>.png`` (RGB), ``.pgn.png`` (segmentation),
    ``_normal_front.png``, ``_normal_back.png`` and ``_<layer>_{complete,visible,ind}.png``."""
    for outfit_id in outfit_ids(shard):
        data = read_views(shard, outfit_id)
        target = Path(folder) / outfit_id

        def save(array, name):
            write_png(target / name, array)

        for v in range(len(data["rgb"])):
            name = f"{v:02d}"
            save(data["rgb"][v], f"{name}.png")
            save(label_image(data["segmentation"][v]), f"{name}.pgn.png")
            save(data["normal_front"][v], f"{name}_normal_front.png")
            save(data["normal_back"][v], f"{name}_normal_back.png")
            for k, category in enumerate(data["layer_categories"]):
                for key, suffix in (("mask_complete", "complete"), ("mask_visible", "visible"),
                                    ("mask_indicator", "ind")):
                    save(data[key][v, k].astype(np.uint8) * 255, f"{name}_{k}_{category}_{suffix}.png")


def contact_sheet(shard, outfit_id, path):
    """One outfit's views: RGB, segmentation, front/back normals, indicator masks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_views(shard, outfit_id)
    n_views = len(data["rgb"])
    rows = [("rgb", data["rgb"]), ("segmentation", label_image(data["segmentation"])),
            ("normal front", data["normal_front"]), ("normal back", data["normal_back"])]
    for k, category in enumerate(data["layer_categories"]):
        rows.append((f"ind {k} {category}", data["mask_indicator"][:, k].astype(np.uint8) * 255))
    fig, axes = plt.subplots(len(rows), n_views, figsize=(1.6 * n_views, 1.6 * len(rows)), squeeze=False)
    for r, (title, images) in enumerate(rows):
        for v in range(n_views):
            ax = axes[r, v]
            ax.imshow(images[v], cmap="gray" if images.ndim == 3 else None, vmin=0, vmax=255)
            ax.set_axis_off()
            if v == 0:
                ax.set_title(title, fontsize=7, loc="left")
    fig.suptitle(outfit_id, fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)


#: The report's gallery renders its outfits' front view again at this size (px).
GALLERY_SIZE = 512


def gallery_strip(folder, path, config=None, seed=0, size=GALLERY_SIZE, gap=4):
    """One outfit as the network sees it, at ``size`` px whatever the shards' size: the RGB
    image, the front normals and the segmentation of its front view (the first of the shards'
    views, rendered again with the same config and seed) side by side (white gaps); written to
    ``path``."""
    from dataclasses import replace

    config = config if isinstance(config, RenderViewsConfig) else RenderViewsConfig.from_dict(config or {})
    data = render_outfit(folder, replace(config, views=1, size=size), seed)
    panels = [data["rgb"][0], data["normal_front"][0], label_image(data["segmentation"][0])]
    height = panels[0].shape[0]
    spacer = np.full((height, gap, 3), 255, np.uint8)
    strip = [panels[0]]
    for panel in panels[1:]:
        strip += [spacer, panel]
    write_png(path, np.concatenate(strip, axis=1))
    return path
