"""``lgn train SHARDS --config C --out RUN``: phases, checkpoints, resume, metrics, loss curve.

Phases (SPEC.md): ``masks`` pre-trains the mask generators and normal networks; ``fields``
trains the SDF and GIF subsystems (``L_sdf + L_gif + w_igr L_igr``) on ground-truth masks and
normals; ``cov`` fine-tunes with the covering loss added (``+ w_cov L_cov``).
"""

import csv
import io
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from torch.nn import functional as F

from lgnprep.config import Config, load_config
from lgnprep.io.atomic import atomic_path, write_text
from lgnprep.net import losses
from lgnprep.net.data import LayeredDataset, collate
from lgnprep.net.model import LayeredGarmentNet

COLUMNS = ("step", "phase", "loss", "l_mask", "l_normal", "l_sdf", "l_gif", "l_igr", "l_cov", "seconds")
PHASES = ("masks", "fields", "cov")


def load_net_config(path):
    """The network's sections of a config file (a preset, or any pipeline config), typed."""
    return load_config(path)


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
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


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
    with atomic_path(png_path) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)


def _schedule(train_config):
    return [(p.name, int(p.steps)) for p in train_config.phases]


def _phase_at(schedule, step):
    boundary = 0
    for name, n in schedule:
        boundary += n
        if step < boundary:
            return name
    return schedule[-1][0]


class Run:
    """A training run in a folder: model, optimiser, loader, and the state a resume restores."""

    def __init__(self, shards, config, out, device=None):
        self.config, self.out = config, Path(out)
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        write_text(self.out / "config.yaml", yaml.safe_dump(config.net_dict(), sort_keys=False))
        self.device = pick_device(device or config.train.device)
        self.seed = config.train.seed
        torch.manual_seed(self.seed)
        data = config.data
        self.dataset = LayeredDataset(shards, data.sdf_points, data.gif_points, data.surface_points, self.seed,
                                      data.outfits, exclude_views=tuple(data.holdout_views))
        self.generator = torch.Generator().manual_seed(self.seed)
        self.loader = torch.utils.data.DataLoader(self.dataset, batch_size=data.batch_size, shuffle=True,
                                                  num_workers=data.workers, collate_fn=collate,
                                                  generator=self.generator, drop_last=False)
        self.model = LayeredGarmentNet(config.model).to(self.device)
        self.optimiser = torch.optim.Adam(self.model.parameters(), lr=config.train.lr)
        self.schedule = _schedule(config.train)
        self.total = sum(n for _, n in self.schedule)
        self.step = 0
        self.last = self.out / "checkpoints" / "last.pt"
        self.metrics = self.out / "metrics.csv"

    def resume(self, log):
        """Restore the last checkpoint, if any, and drop metrics rows written after it."""
        if self.last.exists():
            state = torch.load(self.last, map_location=self.device, weights_only=False)
            self.model.load_state_dict(state["model"])
            self.optimiser.load_state_dict(state["optimizer"])
            self.step = state["step"]
            torch.set_rng_state(state["torch_rng"])
            self.generator.set_state(state["loader_rng"])
            self.dataset.epoch = state["epoch"]
            log(f"resumed from {self.last} at step {self.step}")
        rows = []
        if self.metrics.exists():
            rows = [r for r in csv.DictReader(open(self.metrics)) if int(r["step"]) <= self.step]
        text = io.StringIO()
        writer = csv.DictWriter(text, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
        write_text(self.metrics, text.getvalue())

    def batches(self):
        """Batches forever, one epoch after another (the epoch reseeds the samples)."""
        while True:
            for batch in self.loader:
                yield _to(batch, self.device)
            self.dataset.epoch += 1

    def train_step(self, batch, phase):
        """One optimiser step of ``phase``; returns ``(loss, terms)``."""
        start = time.perf_counter()
        self.model.train()
        terms = dict.fromkeys(COLUMNS[3:-1], torch.zeros((), device=self.device))
        if phase == "masks":
            terms["l_mask"], terms["l_normal"] = mask_losses(self.model, batch)
            loss = terms["l_mask"] + terms["l_normal"]
        else:
            terms["l_sdf"], terms["l_gif"], terms["l_igr"], terms["l_cov"] = field_losses(
                self.model, batch, with_cov=(phase == "cov"))
            weights = self.config.train
            loss = (terms["l_sdf"] + terms["l_gif"] + weights.igr_weight * terms["l_igr"]
                    + weights.cov_weight * terms["l_cov"])
        self.optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.optimiser.step()
        self.step += 1
        return loss, terms, time.perf_counter() - start

    def checkpoint(self):
        state = {"step": self.step, "model": self.model.state_dict(), "optimizer": self.optimiser.state_dict(),
                 "config": self.config.net_dict(), "torch_rng": torch.get_rng_state(),
                 "loader_rng": self.generator.get_state(), "epoch": self.dataset.epoch}
        _save(self.out / "checkpoints" / f"step-{self.step:06d}.pt", state)
        _save(self.last, state)


def train(shards, config, out, device=None, log=print, max_steps=None):
    """Run (or resume) the phases of the config; returns the path of the last checkpoint.

    ``config``: a :class:`~lgnprep.config.Config` or the path of a config file.
    """
    if not isinstance(config, Config):
        config = load_net_config(config)
    run = Run(shards, config, out, device)
    run.resume(log)
    log(f"training on {run.device}: {len(run.dataset)} items ({len(run.dataset.index)} outfits), {run.total} steps "
        + ", ".join(f"{name} {n}" for name, n in run.schedule))
    stop = run.total if max_steps is None else min(run.total, max_steps)
    every = config.train.checkpoint_every
    batches = run.batches()
    with open(run.metrics, "a", newline="") as handle:
        writer = csv.DictWriter(handle, COLUMNS)
        while run.step < stop:
            phase = _phase_at(run.schedule, run.step)
            loss, terms, seconds = run.train_step(next(batches), phase)
            writer.writerow({"step": run.step, "phase": phase, "loss": f"{loss.item():.6g}",
                             **{k: f"{v.item():.6g}" for k, v in terms.items()}, "seconds": f"{seconds:.4f}"})
            handle.flush()
            if run.step % every == 0 or run.step == stop:
                run.checkpoint()
                log(f"step {run.step}/{run.total} {phase}: loss {loss.item():.4g} "
                    f"(sdf {terms['l_sdf'].item():.4g}, gif {terms['l_gif'].item():.4g}, "
                    f"igr {terms['l_igr'].item():.4g}, cov {terms['l_cov'].item():.4g}, "
                    f"mask {terms['l_mask'].item():.4g}, normal {terms['l_normal'].item():.4g})")
    loss_figure(run.metrics, run.out / "loss.png")
    return run.last
