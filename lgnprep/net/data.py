"""A PyTorch Dataset over field and view shards: one item per (outfit, view).

Shards are opened lazily, once per DataLoader worker process. Every item carries the view's
network inputs (image, segmentation, normals, masks, camera) and a seeded random subset of the
outfit's samples with per-slot targets (``lgnprep.net.model.SLOTS``).
"""

import json

import numpy as np
import torch

from lgnprep.categories import N_LABELS, NET_SLOTS as SLOTS
from lgnprep.io.shards import index_shards


class LayeredDataset(torch.utils.data.Dataset):
    def __init__(self, folder, sdf_points=2048, gif_points=1024, surface_points=1024, seed=0, outfits=None,
                 exclude_views=()):
        self.index = index_shards(folder)
        if outfits is not None:
            self.index = {o: self.index[o] for o in outfits}
        self.items = [(o, v) for o, (_, _, n) in self.index.items() for v in range(n) if v not in exclude_views]
        self.counts = (sdf_points, gif_points, surface_points)
        self.seed = seed
        self.epoch = 0
        self._files = {}

    def __len__(self):
        return len(self.items)

    def _file(self, path):
        import h5py

        if path not in self._files:
            self._files[path] = h5py.File(path, "r")
        return self._files[path]

    def __getstate__(self):  # DataLoader workers reopen the files themselves
        state = dict(self.__dict__)
        state["_files"] = {}
        return state

    def __getitem__(self, item):
        outfit_id, view = self.items[item]
        fields_path, views_path, _ = self.index[outfit_id]
        fields = self._file(fields_path)["outfits"][outfit_id]
        views = self._file(views_path)["outfits"][outfit_id]["views"]
        categories = json.loads(fields.attrs["layer_categories"])
        slot = np.array([SLOTS.index(c) for c in categories])
        k = len(SLOTS)
        rng = np.random.default_rng([self.seed, item, self.epoch])
        n_sdf, n_gif, n_surface = self.counts

        def pick(n_rows, count):
            return np.sort(rng.choice(n_rows, size=min(count, n_rows), replace=False))

        rows = pick(fields["sdf/points"].shape[0], n_sdf)
        sdf_values = np.zeros((len(rows), k), np.float32)
        sdf_gif = np.zeros((len(rows), k), np.float32)
        sdf_values[:, slot] = fields["sdf/values"][rows]
        sdf_gif[:, slot] = fields["sdf/gif"][rows]
        gif_rows = pick(fields["gif/points"].shape[0], n_gif)
        gif_values = np.zeros((len(gif_rows), k), np.float32)
        gif_values[:, slot] = fields["gif/values"][gif_rows]
        surface_rows = pick(fields["surface/points"].shape[0], n_surface)
        present = np.zeros(k, np.float32)
        present[slot] = 1

        def by_slot(masks):
            out = np.zeros((k,) + masks.shape[1:], np.float32)
            out[slot] = masks
            return out

        segmentation = views["segmentation"][view]
        onehot = np.eye(N_LABELS, dtype=np.float32)[segmentation].transpose(2, 0, 1)
        normals = [views[key][view].astype(np.float32) / 127.5 - 1.0 for key in ("normal_front", "normal_back")]
        silhouette = views["mask_complete"][view].any(axis=0).astype(np.float32)
        normals = [(n * silhouette[..., None]).transpose(2, 0, 1) for n in normals]
        covers = [(int(slot[j]), int(slot[i])) for j, i in json.loads(fields.attrs["covers"])]
        return {
            "id": f"{outfit_id}/{view}",
            "rgb": torch.from_numpy(views["rgb"][view].astype(np.float32).transpose(2, 0, 1) / 255.0),
            "segmentation": torch.from_numpy(onehot),
            "normal_front": torch.from_numpy(np.ascontiguousarray(normals[0])),
            "normal_back": torch.from_numpy(np.ascontiguousarray(normals[1])),
            "silhouette": torch.from_numpy(silhouette),
            "complete": torch.from_numpy(by_slot(views["mask_complete"][view])),
            "indicator": torch.from_numpy(by_slot(views["mask_indicator"][view])),
            "calib": torch.from_numpy(views["calib"][view].astype(np.float32)),
            "present": torch.from_numpy(present),
            "sdf_points": torch.from_numpy(fields["sdf/points"][rows]),
            "sdf_values": torch.from_numpy(sdf_values),
            "sdf_gif": torch.from_numpy(sdf_gif),
            "gif_points": torch.from_numpy(fields["gif/points"][gif_rows]),
            "gif_values": torch.from_numpy(gif_values),
            "surface_points": torch.from_numpy(fields["surface/points"][surface_rows]),
            "surface_normals": torch.from_numpy(fields["surface/normals"][surface_rows]),
            "surface_slot": torch.from_numpy(slot[fields["surface/layer"][surface_rows]].astype(np.int64)),
            "covers": covers,
        }


def collate(items):
    batch = {}
    for key in items[0]:
        if key in ("id", "covers"):
            batch[key] = [item[key] for item in items]
        else:
            batch[key] = torch.stack([item[key] for item in items])
    return batch
