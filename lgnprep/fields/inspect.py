"""``lgnprep inspect FIELD_SHARD``: what a field shard holds, a picture of it, and the covering check."""

from pathlib import Path

import numpy as np

from lgnprep import conventions
from lgnprep.fields.sample import DATASETS, sample_layers
from lgnprep.io.atomic import atomic_path
from lgnprep.io.shards import check_shard, outfit_ids, read_outfit

#: Samples this close to the inner surface must satisfy s_j < s_i where the cover is this near
#: (lgnprep.conventions; sample-fields marks the samples beside a cover on the same terms).
NEAR_INNER = conventions.COVER_NEAR_INNER
NEAR_COVER = conventions.COVER_NEAR


def covering_check(data):
    """Per covering pair ``[j, i]``, over SDF samples where both GIFs are 1.

    Returns a list of dicts: ``near`` (samples with ``|s_i| < 1 mm`` within 5 cm of the cover
    ``j``), ``near_violations`` (of those, how many have ``s_j >= s_i`` under the cover: must be
    0), ``near_beside`` (those with ``s_j >= s_i`` that lie beside the cover instead,
    ``sdf/beside``: outside it on a patch of the inner layer that never passes through its
    cloth, an arm beside a sleeveless coat; not counted), ``near_uncovered`` (near the inner
    surface but farther than 5 cm from the cover: not checked), ``overlap``, ``holds`` (overlap
    samples with ``s_j < s_i``) and ``fraction`` (``holds / overlap``: a statistic, SPEC.md).
    """
    values, gif, beside = data["sdf/values"], data["sdf/gif"], data["sdf/beside"]
    rows = []
    for j, i in data["covers"]:
        overlap = (gif[:, j] == 1) & (gif[:, i] == 1)
        holds = values[:, j] < values[:, i]
        near_inner = overlap & (np.abs(values[:, i]) < NEAR_INNER)
        near = near_inner & (values[:, j] < NEAR_COVER)
        broken = near & ~holds
        aside = broken & (beside[:, j] == 1)
        rows.append({"pair": [j, i], "overlap": int(overlap.sum()), "holds": int(holds[overlap].sum()),
                     "fraction": float(holds[overlap].mean()) if overlap.any() else float("nan"),
                     "near": int(near.sum()), "near_violations": int((broken & ~aside).sum()),
                     "near_beside": int(aside.sum()), "near_uncovered": int((near_inner & ~near).sum())})
    return rows


def outfit_covering(meta, layers, seed, config):
    """The covering check of :func:`inspect` on an outfit before it is written
    (``lgnprep combine``): its field samples drawn as ``lgnprep sample-fields`` draws them with
    ``config`` (a :class:`~lgnprep.config.SampleFieldsConfig`) and ``seed`` (that stage's seed
    of the outfit), then :func:`covering_check`. Returns ``(rows, problems)``: a problem per
    covering pair with samples near its inner surface that lie outside the cover."""
    data = sample_layers(meta, layers, config, seed)
    data["covers"] = meta["covers"]
    rows = covering_check(data)
    problems = [f"covering check: {row['near_violations']} of {row['near']} field samples within "
                f"{NEAR_INNER * 1000:.0f} mm of layer {row['pair'][1]} lie outside layer {row['pair'][0]}"
                for row in rows if row["near_violations"]]
    return rows, problems


def slice_figure(path, data, title, thickness=0.02):
    """SDF samples in a slab through the outfit's middle (z), coloured by SDF and by GIF per layer."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points, values, gif = data["sdf/points"], data["sdf/values"], data["sdf/gif"]
    middle = np.median(points[:, 2])
    slab = np.abs(points[:, 2] - middle) < thickness
    names = data["layer_names"]
    fig, axes = plt.subplots(2, len(names), figsize=(2.6 * len(names), 6.4), squeeze=False)
    for k, name in enumerate(names):
        ax = axes[0, k]
        limit = 0.1
        scatter = ax.scatter(points[slab, 0], points[slab, 1], c=np.clip(values[slab, k], -limit, limit), s=2,
                             cmap="coolwarm", vmin=-limit, vmax=limit)
        ax.set_title(f"SDF {k}: {name}", fontsize=8)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax = axes[1, k]
        ax.scatter(points[slab, 0], points[slab, 1], c=gif[slab, k], s=2, cmap="gray_r", vmin=0, vmax=1.5)
        ax.set_title(f"GIF {k}", fontsize=8)
        ax.set_aspect("equal")
        ax.set_axis_off()
    fig.colorbar(scatter, ax=axes[0].tolist(), shrink=0.6, label="SDF (m, clipped to 0.1)")
    fig.suptitle(f"{title}: samples within {thickness * 100:.0f} cm of z = {middle:.2f} m", fontsize=9)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    plt.close(fig)


def inspect(shard, png=None, log=print):
    """Print a summary per outfit; write the PNG to ``png`` (none without it: never beside the
    shard, whose folder may not be the user's to write); returns ``(summaries, failures)``.

    Every dataset's checksum is verified first: a damaged shard raises
    :class:`~lgnprep.errors.ShardError` naming the dataset.
    """
    shard = Path(shard)
    check_shard(shard)
    summaries, failures = [], []
    for number, outfit_id in enumerate(outfit_ids(shard)):
        data = read_outfit(shard, outfit_id, DATASETS)
        counts = np.bincount(data["sdf/source_layer"].astype(int) + 1, minlength=len(data["layer_names"]) + 1)
        log(f"{outfit_id}: pose {data['pose']}, layers {', '.join(data['layer_categories'])}; "
            f"SDF samples {len(data['sdf/points'])} (uniform {counts[0]}, per layer {counts[1:].tolist()}), "
            f"surface {len(data['surface/points'])}, GIF {len(data['gif/points'])}")
        checks = covering_check(data)
        for row in checks:
            j, i = row["pair"]
            ok = row["near_violations"] == 0
            log(f"  {data['layer_categories'][j]} ({j}) covers {data['layer_categories'][i]} ({i}): "
                f"{row['fraction'] * 100:.1f}% of {row['overlap']} overlap samples have s_j < s_i; "
                f"near the inner surface {row['near'] - row['near_violations']}/{row['near']} "
                + ("ok" if ok else "FAILED")
                + (f" ({row['near_beside']} more outside it beside the cover, not under it: not counted)"
                   if row.get("near_beside") else "")
                + (f" ({row['near_uncovered']} more > 5 cm from the cover, not checked)" if row["near_uncovered"] else ""))
            if not ok:
                failures.append(f"{outfit_id}: layers {j} over {i}: {row['near_violations']} samples within "
                                f"1 mm of layer {i} have s_{j} >= s_{i}")
        summaries.append({"id": outfit_id, "checks": checks})
        if number == 0 and png:
            slice_figure(png, data, outfit_id)
            log(f"wrote {png}")
    for failure in failures:
        log(f"covering check failed: {failure}")
    return summaries, failures


def shard_checks(shard):
    """The ground-truth checks of :func:`inspect` for one field shard, totalled over its outfits.

    ``{"shard", "outfits", "sdf_samples": [min, max] per outfit, "layers": [min, max],
    "near": n, "near_violations": n, "overlap": n, "holds": n, "fraction": holds / overlap}``:
    ``near`` counts SDF samples within 1 mm of an inner surface (and 5 cm of its cover) in the
    overlap of two GIFs, ``near_violations`` those with ``s_j >= s_i`` (must be 0); ``fraction``
    is the share over all overlap samples with ``s_j < s_i`` (a statistic, SPEC.md)."""
    shard = Path(shard)
    check_shard(shard)
    samples, layers = [], []
    near = violations = overlap = holds = 0
    ids = outfit_ids(shard)
    for outfit_id in ids:
        data = read_outfit(shard, outfit_id, DATASETS)
        samples.append(len(data["sdf/points"]))
        layers.append(len(data["layer_names"]))
        for row in covering_check(data):
            near += row["near"]
            violations += row["near_violations"]
            overlap += row["overlap"]
            holds += row["holds"]
    return {"shard": shard.name, "outfits": len(ids), "sdf_samples": [min(samples), max(samples)],
            "layers": [min(layers), max(layers)], "near": near, "near_violations": violations,
            "overlap": overlap, "holds": holds, "fraction": holds / overlap if overlap else None}
