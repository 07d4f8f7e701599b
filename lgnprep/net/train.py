"""``lgn train SHARDS --config C --out RUN``: phases, checkpoints, resume, metrics, loss curve.

Phases (SPEC.md): ``masks`` pre-trains the mask generators and normal networks; ``fields``
trains the SDF and GIF subsystems (``L_sdf + L_gif + w_igr L_igr``) on ground-truth masks and
normals; ``cov`` fine-tunes with the covering loss added (``+ w_cov L_cov``).
"""

import csv
import os
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from torch.nn import functional as F

from lgnprep.errors import LgnprepError
from lgnprep.net import losses
from lgnprep.net.data import LayeredDataset, collate
from lgnprep.net.model import LayeredGarmentNet

COLUMNS = ("step", "phase", "loss", "l_mask", "l_normal", "l_sdf", "l_gif", "l_igr", "l_cov", "seconds")
PHASES = ("masks", "fields", "cov")


def load_config(path):
    path = Path(path)
    if not path.exists():
        raise LgnprepError(f"{path}: no such config")
    config = yaml.safe_load(path.read_text()) or {}
    for key in ("model", "data", "train"):
        config.setdefault(key, {})
    for phase in config["train"].get("phases", []):
        if phase.get("name") not in PHASES:
            raise LgnprepError(f"{path}: phase {phase!r}: name must be one of {', '.join(PHASES)}")
    return config


def pick_device(name=None):
    if name:
        return torch.device(name)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def _to(batch, device):
    return {k: (v.to(device) if torch.is_tensor(v) else v) for k, v in batch.items()}


def mask_losses(model, batch):
    complete_logits, indicator_logits = model.masks(batch["rgb"], batch["segmentation"])
    present = batch["present"][:, :, None, None]
    bce = F.binary_cross_entropy_with_logits
    l_mask = ((bce(complete_logits, batch["complete"], reduction="none") * present).mean()
              + (bce(indicator_logits, batch["indicator"], reduction="none") * present).mean())
    front, back = model.normals(batch["rgb"], batch["silhouette"])
    l_normal = (front - batch["normal_front"]).abs().mean() + (back - batch["normal_back"]).abs().mean()
    return l_mask, l_normal


def field_losses(model, batch, igr_lambda=losses.IGR_LAMBDA, with_cov=False, cov_lambda=losses.COV_LAMBDA):
    """SDF, GIF, IGR (and covering) losses with ground-truth masks and normals as inputs."""
    calib, present = batch["calib"], batch["present"]
    sdf_features = model.encode_sdf(batch["rgb"], batch["normal_front"], batch["normal_back"], batch["complete"])
    gif_features = model.encode_gif(batch["segmentation"], batch["indicator"])
    points = batch["sdf_points"].clone().requires_grad_(True)
    s = model.query_sdf(sdf_features, calib, points)
    l_sdf = losses.sdf_loss(s, batch["sdf_values"], present)
    h_gif = model.query_gif(gif_features, calib, batch["gif_points"])
    l_gif = losses.gif_loss(h_gif, batch["gif_values"], present)
    # IGR: each surface point on its own layer, eikonal on the SDF samples of present layers
    surface = batch["surface_points"].clone().requires_grad_(True)
    s_surface_all = model.query_sdf(sdf_features, calib, surface)
    s_surface = s_surface_all.gather(2, batch["surface_slot"][..., None])[..., 0]
    (grad_surface,) = torch.autograd.grad(s_surface.sum(), surface, create_graph=True)
    weights = present / present.sum(dim=1, keepdim=True)
    (grad_all,) = torch.autograd.grad((s * weights[:, None, :]).sum(), points, create_graph=True)
    l_igr = losses.igr_loss(s_surface.reshape(-1), grad_surface.reshape(-1, 3),
                            batch["surface_normals"].reshape(-1, 3), grad_all.reshape(-1, 3),
                            torch.ones(s_surface.numel(), dtype=torch.bool, device=s.device), igr_lambda)
    l_cov = s.new_zeros(())
    if with_cov:
        h = model.query_gif(gif_features, calib, batch["sdf_points"])
        l_cov = losses.covering_loss(s, h, batch["covers"], cov_lambda)
    return l_sdf, l_gif, l_igr, l_cov


def _save(path, state):
    tmp = Path(f"{path}.tmp-{os.getpid()}")
    torch.save(state, tmp)
    os.replace(tmp, path)


def loss_figure(metrics_path, png_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = list(csv.DictReader(open(metrics_path)))
    if not rows:
        return
    fig, ax = plt.subplots(figsize=(7, 4))
    steps = np.array([int(r["step"]) for r in rows])
    for key in COLUMNS[2:-1]:
        values = np.array([float(r[key]) for r in rows])
        if np.any(values > 0):
            ax.plot(steps, np.maximum(values, 1e-8), label=key, linewidth=1)
    for phase in PHASES:
        first = [int(r["step"]) for r in rows if r["phase"] == phase]
        if first:
            ax.axvline(first[0], color="gray", linewidth=0.5)
            ax.text(first[0], ax.get_ylim()[1] if ax.get_yscale() == "linear" else 1, phase, fontsize=7)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png_path, dpi=90)
    plt.close(fig)


def train(shards, config_path, out, device=None, log=print, max_steps=None):
    """Run (or resume) the phases of the config; returns the path of the last checkpoint."""
    config = load_config(config_path)
    out = Path(out)
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    device = pick_device(device or config["train"].get("device"))
    seed = int(config["train"].get("seed", 0))
    torch.manual_seed(seed)
    data_cfg = config["data"]
    dataset = LayeredDataset(shards, data_cfg.get("sdf_points", 2048), data_cfg.get("gif_points", 1024),
                             data_cfg.get("surface_points", 1024), seed, data_cfg.get("outfits"),
                             exclude_views=tuple(data_cfg.get("holdout_views", ())))
    generator = torch.Generator().manual_seed(seed)
    loader = torch.utils.data.DataLoader(dataset, batch_size=data_cfg.get("batch_size", 2), shuffle=True,
                                         num_workers=data_cfg.get("workers", 0), collate_fn=collate,
                                         generator=generator, drop_last=False)
    model = LayeredGarmentNet(config["model"]).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=float(config["train"].get("lr", 1e-3)))
    phases = config["train"].get("phases") or [{"name": p, "steps": 100} for p in PHASES]
    schedule = [(p["name"], int(p["steps"])) for p in phases]
    total = sum(n for _, n in schedule)
    last = out / "checkpoints" / "last.pt"
    step = 0
    metrics_path = out / "metrics.csv"
    if last.exists():
        state = torch.load(last, map_location=device, weights_only=False)
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimizer"])
        step = state["step"]
        torch.set_rng_state(state["torch_rng"])
        generator.set_state(state["loader_rng"])
        dataset.epoch = state["epoch"]
        log(f"resumed from {last} at step {step}")
        if metrics_path.exists():  # drop rows written after that checkpoint
            rows = [r for r in csv.DictReader(open(metrics_path)) if int(r["step"]) <= step]
            with open(metrics_path, "w", newline="") as handle:
                writer = csv.DictWriter(handle, COLUMNS)
                writer.writeheader()
                writer.writerows(rows)
    if not metrics_path.exists():
        with open(metrics_path, "w", newline="") as handle:
            csv.DictWriter(handle, COLUMNS).writeheader()
    every = int(config["train"].get("checkpoint_every", 100))
    igr_weight = float(config["train"].get("igr_weight", 0.1))
    cov_weight = float(config["train"].get("cov_weight", 1.0))
    log(f"training on {device}: {len(dataset)} items ({len(dataset.index)} outfits), {total} steps "
        + ", ".join(f"{name} {n}" for name, n in schedule))
    iterator = iter(loader)
    stop = total if max_steps is None else min(total, max_steps)
    with open(metrics_path, "a", newline="") as handle:
        writer = csv.DictWriter(handle, COLUMNS)
        while step < stop:
            boundary = 0
            for name, n in schedule:
                boundary += n
                if step < boundary:
                    phase = name
                    break
            try:
                batch = next(iterator)
            except StopIteration:
                dataset.epoch += 1
                iterator = iter(loader)
                batch = next(iterator)
            batch = _to(batch, device)
            start = time.perf_counter()
            model.train()
            terms = dict.fromkeys(COLUMNS[3:-1], torch.zeros((), device=device))
            if phase == "masks":
                terms["l_mask"], terms["l_normal"] = mask_losses(model, batch)
                loss = terms["l_mask"] + terms["l_normal"]
            else:
                terms["l_sdf"], terms["l_gif"], terms["l_igr"], terms["l_cov"] = field_losses(
                    model, batch, with_cov=(phase == "cov"))
                loss = terms["l_sdf"] + terms["l_gif"] + igr_weight * terms["l_igr"] + cov_weight * terms["l_cov"]
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            step += 1
            row = {"step": step, "phase": phase, "loss": f"{loss.item():.6g}",
                   **{k: f"{v.item():.6g}" for k, v in terms.items()},
                   "seconds": f"{time.perf_counter() - start:.4f}"}
            writer.writerow(row)
            handle.flush()
            if step % every == 0 or step == stop:
                state = {"step": step, "model": model.state_dict(), "optimizer": optimiser.state_dict(),
                         "config": config, "torch_rng": torch.get_rng_state(), "loader_rng": generator.get_state(),
                         "epoch": dataset.epoch}
                _save(out / "checkpoints" / f"step-{step:06d}.pt", state)
                _save(last, state)
                log(f"step {step}/{total} {phase}: loss {loss.item():.4g} "
                    f"(sdf {terms['l_sdf'].item():.4g}, gif {terms['l_gif'].item():.4g}, "
                    f"igr {terms['l_igr'].item():.4g}, cov {terms['l_cov'].item():.4g}, "
                    f"mask {terms['l_mask'].item():.4g}, normal {terms['l_normal'].item():.4g})")
    loss_figure(metrics_path, out / "loss.png")
    return last
