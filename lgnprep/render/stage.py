"""``lgnprep render-views``: outfits -> HDF5 view shards (same planning, resume and executors as
``sample-fields``), optionally PNG files too."""

from pathlib import Path

import numpy as np


def render_views(outfits, out, seed=0, config=None, workers=1, scheduler=None, local_cluster=False,
                 shard=None, outfits_per_shard=16, png=None, log=print):
    from lgnprep.fields.stage import run_stage

    reports = run_stage("views", outfits, out, seed, config, workers, scheduler, local_cluster, shard,
                        outfits_per_shard, log)
    if png:
        for path in sorted(Path(out).glob("views-*.h5")):
            export_png(path, png)
        log(f"wrote PNGs under {png}")
    return reports


def label_image(segmentation):
    """Segmentation labels -> RGB (LGN category colours for garments)."""
    from lgnprep.render.views import LABEL_RGB

    palette = np.zeros((256, 3), np.uint8)
    for label, rgb in LABEL_RGB.items():
        palette[label] = rgb
    return palette[segmentation]


def export_png(shard, folder):
    """Per outfit and view: ``<id>/<view>.png`` (RGB), ``.pgn.png`` (segmentation),
    ``_normal_front.png``, ``_normal_back.png`` and ``_<layer>_{complete,visible,ind}.png``."""
    from PIL import Image

    from lgnprep.fields.shards import outfit_ids, read_outfit
    from lgnprep.render.views import DATASETS

    for outfit_id in outfit_ids(shard):
        data = read_outfit(shard, outfit_id, DATASETS, "views/")
        target = Path(folder) / outfit_id
        target.mkdir(parents=True, exist_ok=True)
        for v in range(len(data["rgb"])):
            name = f"{v:02d}"
            Image.fromarray(data["rgb"][v]).save(target / f"{name}.png")
            Image.fromarray(label_image(data["segmentation"][v])).save(target / f"{name}.pgn.png")
            Image.fromarray(data["normal_front"][v]).save(target / f"{name}_normal_front.png")
            Image.fromarray(data["normal_back"][v]).save(target / f"{name}_normal_back.png")
            for k, category in enumerate(data["layer_categories"]):
                for key, suffix in (("mask_complete", "complete"), ("mask_visible", "visible"),
                                    ("mask_indicator", "ind")):
                    Image.fromarray(data[key][v, k].astype(np.uint8) * 255).save(
                        target / f"{name}_{k}_{category}_{suffix}.png")


def contact_sheet(shard, outfit_id, path):
    """One outfit's views: RGB, segmentation, front/back normals, indicator masks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lgnprep.fields.shards import read_outfit
    from lgnprep.io.atomic import atomic_path
    from lgnprep.render.views import DATASETS

    data = read_outfit(shard, outfit_id, DATASETS, "views/")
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


def main(args):
    from lgnprep.fields.stage import parse_shard

    config = {}
    if args.config:
        import yaml

        data = yaml.safe_load(Path(args.config).read_text()) or {}
        config = data.get("render_views", data)
    if args.views is not None:
        config["views"] = args.views
    if args.size is not None:
        config["size"] = args.size
    reports = render_views(args.outfits, args.out, seed=args.seed, config=config, workers=args.workers,
                           scheduler=args.scheduler, local_cluster=args.local_cluster,
                           shard=parse_shard(args.shard) if args.shard else None,
                           outfits_per_shard=args.outfits_per_shard, png=args.png,
                           log=lambda message: print(message, flush=True))
    return 1 if any(r["failed"] for r in reports) else 0


def add_arguments(parser):
    parser.add_argument("outfits", type=Path, help="outfits folder (lgnprep combine)")
    parser.add_argument("--out", required=True, type=Path, help="shards folder (views-*.h5 beside fields-*.h5)")
    parser.add_argument("--views", type=int, help="views around the vertical axis (default 8)")
    parser.add_argument("--size", type=int, help="image size in pixels (default 512)")
    parser.add_argument("--png", type=Path, help="also write every image as PNG under this folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--config", type=Path, help="YAML with render_views: {views: ..., size: ...}")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--scheduler", help="Dask scheduler address")
    parser.add_argument("--local-cluster", action="store_true")
    parser.add_argument("--shard", help="i/n: only shards with index = i mod n")
    parser.add_argument("--outfits-per-shard", type=int, default=16)
    parser.set_defaults(run=main)
