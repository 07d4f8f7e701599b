"""``lgnprep inspect VIEW_SHARD``: per outfit the views, layers and mask coverage; a contact sheet."""

from pathlib import Path

from lgnprep.io.shards import check_shard, outfit_ids
from lgnprep.render.stage import contact_sheet, read_views


def inspect_views(shard, png=None, log=print):
    """Print a summary per outfit, write the contact sheet of the first to ``png`` (none without
    it); ``(summaries, [])``.

    Every dataset's checksum is verified first (:func:`lgnprep.io.shards.check_shard`)."""
    shard = Path(shard)
    check_shard(shard)
    summaries = []
    for number, outfit_id in enumerate(outfit_ids(shard)):
        data = read_views(shard, outfit_id)
        complete = data["mask_complete"].mean(axis=(0, 2, 3))
        visible = data["mask_visible"].mean(axis=(0, 2, 3))
        log(f"{outfit_id}: {len(data['rgb'])} views of {data['rgb'].shape[1]}x{data['rgb'].shape[2]}, layers "
            + ", ".join(f"{c} (complete {a * 100:.1f}%, visible {b * 100:.1f}%)"
                        for c, a, b in zip(data["layer_categories"], complete, visible)))
        summaries.append({"id": outfit_id, "complete": complete.tolist(), "visible": visible.tolist()})
        if number == 0 and png:
            contact_sheet(shard, outfit_id, png)
            log(f"wrote {png}")
    return summaries, []
