"""``lgnprep export --format lgn [OUTFITS] --out DIR``: outfits in the layout the official LGN
training code reads unmodified (:mod:`lgnprep.export.layout`, ``docs/export.md``).

Each outfit maps to one of the four official combos by its inner layers; each of its views
becomes an item of its own (pose ``<pose>-v<k>``, plus ``-b<hash>`` for a body other than the
default), rendered with the official camera at 512 px on a white background, with its samples
rotated into that view's frame. Outfits with no official counterpart, or too large for the
frame, are counted and named in the summary, never silently lost.

The official layout shares the body and the inner garments across outfits (one label file per
pose and garment id): a shared file is written once, from the geometry it describes, and a
second outfit that maps to the same file must bring the same geometry — else the export stops
with an error naming both outfits.
"""

import hashlib
import json
import pickle
from pathlib import Path

import numpy as np
import yaml

from lgnprep.categories import BODY_LABELS, LABELS, LGN_BGR, LGN_NAME_SLOTS
from lgnprep.config import Config, RenderViewsConfig
from lgnprep.errors import LgnprepError
from lgnprep.export.layout import (COAT_READ, COMBOS, FRAME_CENTER, FRAME_HIGH, FRAME_LOW, IMAGE_SIZE,
                                   label_paths, mask_paths, official_combo, safe_id, stem)
from lgnprep.export.samples import Frame, LayerSamples
from lgnprep.io.atomic import atomic_path, write_png, write_text
from lgnprep.names import EXPORT_SUMMARY, resolved_config
from lgnprep.outfits.folder import categories as outfit_categories
from lgnprep.outfits.folder import list_outfits, load_outfit, read_meta
from lgnprep.render.views import cameras, render_outfit
from lgnprep.run.progress import Progress
from lgnprep.run.seeds import derive_seed

SUMMARY = EXPORT_SUMMARY
CONFIG_FILE = resolved_config("export")
#: pgn colours: the body white, garments in the official colours (RGB: their BGR reversed).
PGN_RGB = np.zeros((256, 3), np.uint8)
PGN_RGB[[LABELS[name] for name in BODY_LABELS]] = 255
for _category, _bgr in LGN_BGR.items():
    PGN_RGB[LABELS[_category]] = _bgr[::-1]


def body_tag(meta):
    """``""`` for anny's default body, else ``-b<8 hex>`` of the phenotype (one body per pose folder)."""
    phenotype = (meta.get("body") or {}).get("phenotype")
    if not phenotype or all(abs(v - 0.5) < 1e-12 for v in phenotype.values()):
        return ""
    return "-b" + hashlib.sha256(json.dumps(phenotype, sort_keys=True).encode()).hexdigest()[:8]


def view_frames(body_vertices, views):
    """One :class:`Frame` per view: rotated so that view's camera looks along -Z, the body's
    bounding-box centre at the image centre, metres kept."""
    center = (body_vertices.min(axis=0) + body_vertices.max(axis=0)) / 2
    frames = []
    for _, pose, _ in cameras(center, 1.0, views)[0]:
        rotation = np.stack([pose[:3, 0], pose[:3, 1], pose[:3, 2]])  # right, up, backward
        frames.append(Frame(rotation, center, FRAME_CENTER.copy()))
    return frames


def _fits(layers, frames):
    """None, or why the outfit leaves the official box in some view."""
    for k, frame in enumerate(frames):
        points = np.concatenate([frame.forward(l.vertices) for l in layers])
        low, high = points.min(axis=0), points.max(axis=0)
        if (low <= FRAME_LOW).any() or (high >= FRAME_HIGH).any():
            return (f"view {k}: extends over {np.round(low, 3).tolist()} .. {np.round(high, 3).tolist()} m, "
                    f"the official frame is {FRAME_LOW.tolist()} .. {FRAME_HIGH.tolist()}")
    return None


def _digest(layers, upto, center):
    digest = hashlib.sha256(np.asarray(center, dtype=np.float64).tobytes())
    for layer in layers[:upto + 1]:
        digest.update(np.ascontiguousarray(layer.vertices, dtype=np.float64).tobytes())
        digest.update(np.ascontiguousarray(layer.faces, dtype=np.int64).tobytes())
    return digest.hexdigest()


class Exporter:
    """One export run into ``out``: the shared-file registry and the summary."""

    def __init__(self, out, config, log):
        self.out, self.config, self.log = Path(out), config, log
        self.views = config.render_views.views
        self.render_config = RenderViewsConfig.from_dict(
            {**config.render_views.as_dict(), "size": IMAGE_SIZE}, "export: render_views")
        self.shared = {}  # relative path -> (geometry digest, outfit id)
        self.ids = {}  # safe id -> garment id
        self.summary = {"combos": {combo: {"outfits": 0, "items": 0} for combo in COMBOS}, "unmapped": {}, "invalid": {},
                        "outside_frame": {}, "coat_not_read": [], "sdf_values": 0, "sdf_clipped": 0,
                        "ids": {category: [] for category in LGN_NAME_SLOTS}, "items": {}}

    def safe(self, name):
        safe = safe_id(name)
        if self.ids.setdefault(safe, name) != name:
            raise LgnprepError(f"garments {self.ids[safe]!r} and {name!r} both become {safe!r} in the official "
                               "file names (which allow only letters, digits and '-'): rename one")
        return safe

    def claim(self, path, digest, outfit_id):
        """True if ``path`` is new (to write); False if written already from the same geometry."""
        if path not in self.shared:
            self.shared[path] = (digest, outfit_id)
            return True
        if self.shared[path][0] != digest:
            raise LgnprepError(f"{self.out / path}: outfits {self.shared[path][1]} and {outfit_id} give different "
                               "geometry for the same body, pose and garments (the official layout shares this file)")
        return False

    def write_pickle(self, path, data):
        with atomic_path(self.out / path) as tmp, open(tmp, "wb") as handle:
            pickle.dump(data, handle, protocol=4)

    def export(self, folder):
        meta = read_meta(folder)
        outfit_id = meta["id"]
        combo, reason = official_combo(outfit_categories(meta)[1:])
        if combo is None:
            self.summary["unmapped"][outfit_id] = reason
            return
        _, layers = load_outfit(folder)
        frames = view_frames(layers[0].vertices, self.views)
        problem = _fits(layers, frames)
        if problem:
            self.summary["outside_frame"][outfit_id] = problem
            return
        ids = {layer.category: self.safe(layer.name) for layer in layers[1:]}
        for category, garment_id in ids.items():
            if garment_id not in self.summary["ids"][category]:
                self.summary["ids"][category].append(garment_id)
        if "coat" in ids and combo not in COAT_READ:
            self.summary["coat_not_read"].append(outfit_id)
        poses = [f"{safe_id(meta['pose'])}-v{k}{body_tag(meta)}" for k in range(self.views)]
        views = render_outfit(folder, self.render_config, derive_seed(self.config.seed, f"export-{outfit_id}"),
                              frame=(frames[0].center, 1.0))
        self._write_renders(combo, poses, ids, views, outfit_id, frames)
        self._write_labels(combo, poses, ids, layers, views, frames, outfit_id)
        self.summary["combos"][combo]["outfits"] += 1
        self.summary["combos"][combo]["items"] += self.views

    def _write_renders(self, combo, poses, ids, views, outfit_id, frames):
        silhouette = views["segmentation"] > 0  # what the pgn paints
        for k, pose in enumerate(poses):
            name = stem(pose, ids)
            rgb = np.where(silhouette[k][..., None], views["rgb"][k], 255).astype(np.uint8)
            write_png(self.out / "RENDERS" / combo / f"{name}.png", rgb)
            write_png(self.out / "RENDERS" / combo / f"{name}.pgn.png", PGN_RGB[views["segmentation"][k]])
            self.summary["items"][f"{combo}/{name}"] = {"outfit": outfit_id, "view": k, "frame": frames[k].as_dict()}

    def _write_labels(self, combo, poses, ids, layers, views, frames, outfit_id):
        paths = [label_paths(combo, pose, ids) for pose in poses]
        for index, layer in enumerate(layers):
            digest = _digest(layers, index, frames[0].center)
            new = [self.claim(p[layer.category], digest, outfit_id) for p in paths]
            if not any(new):
                continue
            key = paths[0][layer.category]
            samples = LayerSamples(layer.vertices, layer.faces, index > 0, self.config.sample_fields,
                                   np.random.default_rng(derive_seed(self.config.seed, key)))
            for k, (frame, p) in enumerate(zip(frames, paths)):
                path = p[layer.category]
                data, clipped, total = samples.pickle(frame, np.random.default_rng(derive_seed(self.config.seed, path)))
                self.write_pickle(path, data)
                self.summary["sdf_clipped"] += clipped
                self.summary["sdf_values"] += total
                if index > 0:
                    mask, ind = mask_paths(path, ids[layer.category])
                    write_png(self.out / mask, views["mask_complete"][k, index].astype(np.uint8) * 255)
                    write_png(self.out / ind, views["mask_indicator"][k, index].astype(np.uint8) * 255)


def export_lgn(outfits, out, config=None, log=print):
    """Export every outfit folder under ``outfits`` to ``out``; returns the summary dict (also
    written to ``OUT/export_summary.json``). ``config``: a :class:`~lgnprep.config.Config`
    (``seed``, ``sample_fields`` counts, ``render_views.views``)."""
    config = config or Config()
    exporter = Exporter(out, config, log)
    write_text(exporter.out / CONFIG_FILE, yaml.safe_dump(
        {"seed": config.seed, "sample_fields": config.sample_fields.as_dict(),
         "render_views": exporter.render_config.as_dict(), "outfits": str(outfits)}, sort_keys=False))
    for combo in COMBOS:  # the loader lists all four
        (exporter.out / "RENDERS" / combo).mkdir(parents=True, exist_ok=True)
    folders = list_outfits(outfits)
    progress = Progress(len(folders), "outfits", log, name="export")
    for folder in folders:
        try:
            load_outfit(folder)  # validates outfit.json and reads its meshes
        except LgnprepError as error:  # a bad outfit folder is skipped and counted; the others go on
            exporter.summary["invalid"][Path(folder).name] = " ".join(str(error).split())
        else:
            exporter.export(folder)
        progress.advance()
    progress.close()
    summary = exporter.summary
    summary["sdf_clipped_fraction"] = summary["sdf_clipped"] / max(summary["sdf_values"], 1)
    summary["ids"] = {category: sorted(ids) for category, ids in summary["ids"].items()}
    write_text(exporter.out / SUMMARY, json.dumps(summary, indent=1))
    log(format_summary(summary))
    return summary


def format_summary(summary):
    lines = [f"{'official combo':<16} {'outfits':>7} {'items':>6}"]
    lines += [f"{combo:<16} {row['outfits']:>7} {row['items']:>6}" for combo, row in summary["combos"].items()]
    lines.append(f"SDF targets clipped to the decoder's range: {summary['sdf_clipped']} of {summary['sdf_values']}")
    lines.append("garment ids for TrainData's lists: " + "; ".join(
        f"{category}s {ids}" for category, ids in summary["ids"].items()))
    if summary["coat_not_read"]:
        lines.append(f"{len(summary['coat_not_read'])} outfits have a coat the official loader does not read "
                     f"(only in {', '.join(COAT_READ)}): {', '.join(summary['coat_not_read'])}")
    for key, what in (("unmapped", "no official combination"), ("outside_frame", "outside the official frame"),
                      ("invalid", "invalid outfit folder")):
        for outfit_id, reason in summary[key].items():
            lines.append(f"not exported ({what}): {outfit_id}: {reason}")
    return "\n".join(lines)
