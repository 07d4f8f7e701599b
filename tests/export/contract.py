"""The official LGN loaders' contract, re-derived from their code (github alakhag/lgn,
``libs/data.py``: ``TrainData``, ``ImageDataset``; ``libs/model/net.py``: ``query``) and written
here independently of lgnprep.export: walk an export the way they do and load every item."""

import os
import pickle
from pathlib import Path

import numpy as np
import scipy.ndimage
from PIL import Image

COMBOS = ["shirt_pant_coat", "pant_shirt_coat", "skirt_shirt", "dress"]
BGR = {"shirt": [0, 65, 145], "pant": [65, 0, 65], "coat": [65, 145, 0], "skirt": [65, 0, 145],
       "dress": [145, 65, 65]}
GARMENT_KEYS = {"surface_pts", "nmls", "P", "sdf", "ind_surface_pts", "ind_nmls", "ind_P", "ind_sdf", "ind_edges"}


def labels_of(root, combo, sub):
    """TrainData's label files of one item (its __init__ loop body)."""
    pose, pant, shirt, coat, skirt, dress = sub.split("_")
    base = Path(root) / "LABELS" / "posed_individual_garments" / f"pose_{pose}"
    lfolder = Path(root) / "LABELS" / "GARMENTS" / combo / f"pose_{pose}"
    first = combo.split("_")[0]
    if first == "pant":
        return {"body": base / "smpl.pkl", "pant": base / "pant" / f"{pant}_data.pkl",
                "shirt": lfolder / pant / shirt / f"{shirt}_data.pkl"}
    if first == "shirt":
        label = {"body": base / "smpl.pkl", "shirt": base / "shirt" / f"{shirt}_data.pkl",
                 "pant": lfolder / shirt / pant / f"{pant}_data.pkl"}
        if coat:
            label["coat"] = lfolder / shirt / pant / "Coats" / f"{coat}_data.pkl"
        return label
    if first == "skirt":
        return {"body": base / "smpl_female.pkl", "skirt": base / "skirt" / f"{skirt}_data.pkl",
                "shirt": lfolder / skirt / shirt / f"{shirt}_data.pkl"}
    return {"body": base / "smpl_female.pkl", "dress": base / "dress" / f"{dress}_data.pkl"}


def masks_of(root, combo, sub):
    """ImageDataset's (complete, indicator) mask files of one item (shirt_pant_coat, pant_shirt_coat)."""
    pose, pant, shirt, coat, skirt, dress = sub.split("_")
    base = Path(root) / "posed_individual_garments" / f"pose_{pose}"
    lfolder = Path(root) / "GARMENTS" / combo / f"pose_{pose}"
    if combo == "pant_shirt_coat":
        return {"pant": (base / "pant" / f"{pant}_mask.png", base / "pant" / f"{pant}_ind.png"),
                "shirt": (lfolder / pant / shirt / f"{shirt}_mask.png", lfolder / pant / shirt / f"{shirt}_ind.png")}
    files = {"shirt": (base / "shirt" / f"{shirt}_mask.png", base / "shirt" / f"{shirt}_ind.png"),
             "pant": (lfolder / shirt / pant / f"{pant}_mask.png", lfolder / shirt / pant / f"{pant}_ind.png")}
    if coat:
        files["coat"] = (lfolder / shirt / pant / "Coats" / f"{coat}_mask.png",
                         lfolder / shirt / pant / "Coats" / f"{coat}_ind.png")
    return files


def pgn_mask(pgn_rgb, garment):
    """TrainData.get_mask: cv2.inRange on the BGR image, +-5 around the official colour."""
    bgr = pgn_rgb[..., ::-1].astype(int)
    low, high = np.array(BGR[garment]) - 5, np.array(BGR[garment]) + 5
    return ((bgr >= low) & (bgr <= high)).all(axis=-1)


def pixels(points, size=512):
    """orthogonal() with CALLIBS, query's y flip, index()'s pixel centres: the pixel of each point."""
    x, y = points[:, 0], points[:, 1] + 0.34
    u, v = x, -y
    cols = np.floor((u + 1) / 2 * size).astype(int)
    rows = np.floor((v + 1) / 2 * size).astype(int)
    return rows, cols


def walk(root):
    """Load every item as the official loaders do; returns a list of per-item dicts."""
    items = []
    for combo in COMBOS:
        for fi in os.listdir(Path(root) / "RENDERS" / combo):  # fails if a combo folder is missing
            if "pgn" in fi:
                continue
            sub = fi.split(".")[0]
            assert len(sub.split("_")) == 6, fi
            image = np.asarray(Image.open(Path(root) / "RENDERS" / combo / f"{sub}.png").convert("RGB"))
            pgn = np.asarray(Image.open(Path(root) / "RENDERS" / combo / f"{sub}.pgn.png").convert("RGB"))
            assert image.shape == pgn.shape == (512, 512, 3)
            labels = {}
            for garment, path in labels_of(root, combo, sub).items():
                with open(path, "rb") as handle:
                    data = pickle.load(handle, encoding="latin1")
                expected = GARMENT_KEYS if garment != "body" else {"surface_pts", "nmls", "P", "sdf"}
                assert expected <= set(data), (path, set(data))
                for key in ("surface_pts", "nmls", "P") + (("ind_surface_pts", "ind_nmls", "ind_P", "ind_edges")
                                                          if garment != "body" else ()):
                    assert data[key].ndim == 2 and data[key].shape[1] == 3, (path, key, data[key].shape)
                    assert data[key].T.shape[0] == 3  # the loader feeds x.T, (3, N), to query()
                assert data["sdf"].shape == (len(data["P"]),)
                if garment != "body":
                    assert data["ind_sdf"].shape == (len(data["ind_P"]),)
                labels[garment] = data
            masks = {}
            if combo in ("shirt_pant_coat", "pant_shirt_coat"):
                for garment, (mask, ind) in masks_of(root, combo, sub).items():
                    masks[garment] = (np.asarray(Image.open(mask).convert("L")) > 0,
                                      np.asarray(Image.open(ind).convert("L")) > 0)
            items.append({"combo": combo, "stem": sub, "image": image, "pgn": pgn, "labels": labels, "masks": masks})
    return items


def silhouette_share(item):
    """Per layer: the share of its surface samples whose pixel (one allowed) is in the clothed
    silhouette (any non-zero pgn pixel)."""
    silhouette = (item["pgn"] > 0).any(axis=-1)
    grown = scipy.ndimage.binary_dilation(silhouette, np.ones((3, 3), bool))
    shares = {}
    for garment, data in item["labels"].items():
        rows, cols = pixels(data["surface_pts"])
        inside = (rows >= 0) & (rows < 512) & (cols >= 0) & (cols < 512)
        hit = np.zeros(len(rows), bool)
        hit[inside] = grown[rows[inside], cols[inside]]
        shares[garment] = hit.mean()
    return shares
