"""A PyTorch Dataset over field and view shards: one item per (outfit, view).

Shards are opened lazily, once per DataLoader worker process. Every item carries the view's
network inputs and image targets, and a seeded random subset of the outfit's samples (a
contiguous run of its shuffled rows) with per-slot targets (slots:
:data:`lgnprep.categories.NET_SLOTS`). After :func:`prepare`, images are in [-1, 1] as the
authors' loader normalises them; masks in {0, 1}.

Item keys (``K`` slots, ``H x W`` pixels; the pixels as stored, uint8 and channels last, turned
into channels-first floats by :func:`prepare` once per batch): ``image (H, W, 3)``,
``segmentation (H, W)`` (``prepare`` makes ``pgn (3, H, W)``, the segmentation in its colours),
``visible``, ``complete``, ``indicator`` ``(K, H, W)`` (slot 0, the body: the clothed silhouette
for ``visible`` and ``complete``, as the authors' body mask), ``normal_front``, ``normal_back``
``(H, W, 3)`` (camera space; ``prepare`` zeroes them outside the silhouette), ``calib (4, 4)``,
``present (K,)``, ``sdf_points (P, 3)``, ``sdf_values (P, K)``,
``sdf_gif (P, K)``, ``gif_points (G, 3)``, ``gif_values (G, K)``, ``surface_points (S, 3)``,
``surface_normals (S, 3)``, ``surface_slot (S,)``, ``covers`` (slot pairs), ``id``.
"""

import json

import numpy as np
import torch

from lgnprep.categories import LABEL_RGB, NET_SLOTS as SLOTS
from lgnprep.io.shards import index_shards
from lgnprep.run.bounded import Bounded

#: Segmentation label -> colour in [-1, 1], as the PGN image the mask generators read.
PGN_COLOURS = np.zeros((256, 3), np.float32)
for _label, _rgb in LABEL_RGB.items():
    PGN_COLOURS[_label] = np.asarray(_rgb, np.float32) / 127.5 - 1.0


#: Outfits whose dataset handles a loader keeps (the least recently used is dropped first).
OPEN_OUTFITS = 256
#: What an item reads from an outfit's field and view groups.
FIELD_DATASETS = ("sdf/points", "sdf/values", "sdf/gif", "gif/points", "gif/values", "surface/points",
                  "surface/normals", "surface/layer")
VIEW_DATASETS = ("rgb", "segmentation", "mask_visible", "mask_complete", "mask_indicator", "normal_front",
                 "normal_back", "calib")


def off_front(azimuth):
    """Degrees (0-180) between each azimuth and the front (0 deg): 315 is 45 off."""
    return np.abs((np.asarray(azimuth, np.float64) + 180.0) % 360.0 - 180.0)


def near_front_views(index, band):
    """``{outfit id: [view, ...]}``: the views of each outfit whose azimuth lies within ``band``
    degrees of the front (0 deg); ``index``: :func:`~lgnprep.io.shards.index_shards`'."""
    import h5py

    if band >= 180:
        return {o: list(range(n)) for o, (_, _, n) in index.items()}
    by_file = {}
    for outfit_id, (_, views_path, _) in index.items():
        by_file.setdefault(views_path, []).append(outfit_id)
    out = {}
    for path, outfit_ids in by_file.items():
        with h5py.File(path, "r") as handle:
            for outfit_id in outfit_ids:
                azimuth = np.asarray(handle["outfits"][outfit_id]["views"]["azimuth_deg"], np.float64)
                out[outfit_id] = [int(v) for v in np.flatnonzero(off_front(azimuth) <= band + 1e-6)]
    return out


def split_outfits(outfit_ids, holdout_combinations):
    """``(training ids, held-out ids)``: the last ``holdout_combinations`` garment combinations
    (the ``o<NNNN>`` prefix of an id, in every pose) are held out."""
    combinations = sorted({outfit_id.split("_", 1)[0] for outfit_id in outfit_ids})
    held = set(combinations[len(combinations) - holdout_combinations:]) if holdout_combinations else set()
    train = [o for o in outfit_ids if o.split("_", 1)[0] not in held]
    return train, [o for o in outfit_ids if o.split("_", 1)[0] in held]


class LayeredDataset(torch.utils.data.Dataset):
    def __init__(self, folder, sdf_points=2048, gif_points=1024, surface_points=1024, seed=0, outfits=None,
                 exclude_views=(), azimuth_band=180.0):
        self.index = index_shards(folder)
        if outfits is not None:
            self.index = {o: self.index[o] for o in outfits}
        near = near_front_views(self.index, azimuth_band)
        self.items = [(o, v) for o in self.index for v in near[o] if v not in exclude_views]
        self.counts = (sdf_points, gif_points, surface_points)
        self.seed = seed
        self.epoch = 0
        self._files = {}
        self._outfits = Bounded(OPEN_OUTFITS)

    def __len__(self):
        return len(self.items)

    def _file(self, path):
        import h5py

        if path not in self._files:
            # no chunk cache: in a random order over many outfits a chunk is rarely read twice
            # soon, and a cache per open dataset would cost memory for every outfit held open
            self._files[path] = h5py.File(path, "r", rdcc_nbytes=0)
        return self._files[path]

    def __getstate__(self):  # DataLoader workers reopen the files themselves
        state = dict(self.__dict__)
        state["_files"] = {}
        state["_outfits"] = Bounded(OPEN_OUTFITS)
        return state

    def _outfit(self, outfit_id):
        """The outfit's datasets (h5py handles, looked up once: a lookup costs as much as a
        small read) and its slots, present flags and covering pairs."""
        def make():
            fields_path, views_path, _ = self.index[outfit_id]
            fields = self._file(fields_path)["outfits"][outfit_id]
            views = self._file(views_path)["outfits"][outfit_id]["views"]
            slot = np.array([SLOTS.index(c) for c in json.loads(fields.attrs["layer_categories"])])
            present = np.zeros(len(SLOTS), np.float32)
            present[slot] = 1
            return {
                "fields": {name: fields[name] for name in FIELD_DATASETS},
                "views": {name: views[name] for name in VIEW_DATASETS},
                "slot": slot,
                "present": present,
                "covers": [(int(slot[j]), int(slot[i])) for j, i in json.loads(fields.attrs["covers"])],
            }

        return self._outfits.get(outfit_id, make)

    def _samples(self, fields, slot, rng):
        k = len(SLOTS)
        n_sdf, n_gif, n_surface = self.counts

        def window(name, count):
            # the rows are shuffled when written (docs/shards.md): a contiguous run of them is a
            # uniform random subset, read as one slice (a point selection costs ten times more)
            n_rows = fields[name].shape[0]
            n = min(count, n_rows)
            start = int(rng.integers(0, n_rows - n + 1))
            return slice(start, start + n)

        def padded(name, rows, dtype=np.float32):
            values = fields[name][rows]
            out = np.zeros((len(values), k), dtype)
            out[:, slot] = values
            return out

        rows = window("sdf/points", n_sdf)
        gif_rows = window("gif/points", n_gif)
        surface_rows = window("surface/points", n_surface)
        return {
            "sdf_points": torch.from_numpy(fields["sdf/points"][rows]),
            "sdf_values": torch.from_numpy(padded("sdf/values", rows)),
            "sdf_gif": torch.from_numpy(padded("sdf/gif", rows)),
            "gif_points": torch.from_numpy(fields["gif/points"][gif_rows]),
            "gif_values": torch.from_numpy(padded("gif/values", gif_rows)),
            "surface_points": torch.from_numpy(fields["surface/points"][surface_rows]),
            "surface_normals": torch.from_numpy(fields["surface/normals"][surface_rows]),
            "surface_slot": torch.from_numpy(slot[fields["surface/layer"][surface_rows]].astype(np.int64)),
        }

    def _images(self, views, view, slot):
        """The view's pixels as stored (uint8): :func:`prepare` turns them into the network's
        floats where the batch is used (on the GPU when there is one)."""
        k = len(SLOTS)
        complete_layers = views["mask_complete"][view]
        silhouette = body_mask(views["mask_visible"][view])

        def by_slot(masks):
            out = np.zeros((k,) + masks.shape[1:], np.uint8)
            out[slot] = masks
            out[0] = silhouette
            return torch.from_numpy(out)

        return {
            "image": torch.from_numpy(views["rgb"][view]),
            "segmentation": torch.from_numpy(views["segmentation"][view]),
            "visible": by_slot(views["mask_visible"][view]),
            "complete": by_slot(complete_layers),
            "indicator": by_slot(views["mask_indicator"][view]),
            "normal_front": torch.from_numpy(views["normal_front"][view]),
            "normal_back": torch.from_numpy(views["normal_back"][view]),
            "calib": torch.from_numpy(views["calib"][view].astype(np.float32)),
        }

    def __getitem__(self, item):
        outfit_id, view = self.items[item]
        outfit = self._outfit(outfit_id)
        slot = outfit["slot"]
        rng = np.random.default_rng([self.seed, item, self.epoch])
        return {
            "id": f"{outfit_id}/{view}",
            **self._images(outfit["views"], view, slot),
            "present": torch.from_numpy(outfit["present"].copy()),
            **self._samples(outfit["fields"], slot, rng),
            "covers": list(outfit["covers"]),
        }


def body_mask(visible):
    """The body's mask, ``(H, W) bool``, from the view's visible masks ``(L, H, W)``: the clothed
    silhouette, where a pixel's centre ray meets a surface. The same pixels as
    ``segmentation != 0``, the body mask inference builds from a segmentation
    (:func:`lgnprep.net.infer.encode_view`); the union of the complete masks also held the pixels
    drawn for triangle edges, a 1.6% rim where normals and image are background."""
    return np.asarray(visible).any(axis=0)


def collate(items):
    batch = {}
    for key in items[0]:
        if key in ("id", "covers"):
            batch[key] = [item[key] for item in items]
        else:
            batch[key] = torch.stack([item[key] for item in items])
    return batch


def prepare(batch, device="cpu"):
    """A collated batch on ``device`` with the network's inputs and targets as floats: ``image``
    and the normals in [-1, 1] (normals 0 outside the clothed silhouette), ``pgn (B, 3, H, W)``
    the segmentation in its colours, masks in {0, 1}. Items carry the stored uint8 pixels (a
    quarter of the bytes through the loader); the arithmetic happens here, once per batch."""
    out = {k: (v.to(device) if torch.is_tensor(v) else v) for k, v in batch.items()}
    for key in ("visible", "complete", "indicator"):
        out[key] = out[key].float()
    silhouette = out["complete"][:, :1] > 0

    def channels_first(pixels):
        return pixels.permute(0, 3, 1, 2).float() / 127.5 - 1.0

    out["image"] = channels_first(out["image"]).contiguous()
    for key in ("normal_front", "normal_back"):
        out[key] = torch.where(silhouette, channels_first(out[key]), torch.zeros((), device=out[key].device))
    palette = torch.from_numpy(PGN_COLOURS).to(out["segmentation"].device)
    out["pgn"] = palette[out.pop("segmentation").long()].permute(0, 3, 1, 2).contiguous()
    return out
