"""``lgn train SHARDS``: phases, checkpoints, resume, metrics, loss curve.

The schedule of the paper and of the authors' code (SPEC.md, ``docs/net.md``):

* ``masks``: the Garment Mask and Indicator Mask generators (PGN image + visible mask -> complete
  / indicator mask, L1 as the authors train them) and the front/back normal networks (L1 on the
  ground-truth normal maps);
* ``fields``: the SDF subsystem (``L_sdf`` + IGR per layer) and the GIF subsystem (BCE) on the
  *predicted* masks and normals of the frozen generators;
* ``cov``: the same, plus the covering loss ``L_cov`` (λ = 0.2) on the SDFs, with the predicted
  GIFs detached (so it moves the SDFs, not the GIFs).

Batches follow a seeded order per epoch, and a checkpoint records the epoch and the position in
it: a run resumed from a checkpoint continues exactly as the uninterrupted one. Checkpoints hold
tensors and plain data only and are read with ``torch.load(weights_only=True)``.
"""

import csv
import io
import pickle
import time
from pathlib import Path

import numpy as np
import torch
import yaml

from lgnprep.categories import NET_SLOTS as SLOTS
from lgnprep.config import Config, load_config
from lgnprep.errors import LgnprepError
from lgnprep.io.atomic import atomic_path, write_text
from lgnprep.io.safety import quote
from lgnprep.io.shards import index_shards
from lgnprep.names import LOSS_PICTURE, METRICS, resolved_config
from lgnprep.net import losses
from lgnprep.net.data import LayeredDataset, collate, prepare, split_outfits
from lgnprep.net.model import LayeredGarmentNet
from lgnprep.net.weights import check_state_dict, load_normal_weights
from lgnprep.run.progress import Progress

COLUMNS = ("step", "phase", "loss", "l_mask", "l_normal", "l_sdf", "l_gif", "l_igr", "l_cov", "seconds")
PHASES = ("masks", "fields", "cov")


def pick_device(name=None):
    if name:
        return torch.device(name)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


def _to(batch, device):
    return prepare(batch, device)


def layer_rows(present, garments_only=False):
    """``(items, slots)`` of every present layer, item-major: the rows the subsystems run on."""
    items, slots = torch.nonzero(present > 0, as_tuple=True)
    if garments_only:
        keep = slots > 0
        items, slots = items[keep], slots[keep]
    return items, slots.tolist()


def mask_losses(model, batch, normals=True):
    """``(l_mask, l_normal)``: the generators against the ground-truth masks and normals
    (``normals=False``: pretrained, frozen normal networks; ``l_normal`` is 0)."""
    items, slots = layer_rows(batch["present"], garments_only=True)
    rows = torch.arange(len(items), device=items.device)
    index = torch.as_tensor(slots, device=items.device)
    visible = batch["visible"][items, index][:, None]
    complete, indicator = model.masks(batch["pgn"][items], visible, slots)
    l_mask = ((complete - batch["complete"][items, index][:, None]).abs().mean()
              + (indicator - batch["indicator"][items, index][:, None]).abs().mean()) if len(rows) else 0
    if not normals:
        return l_mask, torch.zeros((), device=batch["image"].device)
    front, back = model.normals(batch["image"])
    l_normal = (front - batch["normal_front"]).abs().mean() + (back - batch["normal_back"]).abs().mean()
    return l_mask, l_normal


@torch.no_grad()
def predicted_inputs(model, batch):
    """What the frozen generators give the subsystems: per layer row its mask (garments: the
    predicted complete mask; the body: the clothed silhouette), per garment row its predicted
    indicator mask, per item the predicted normals. Masks are clamped to [0, 1]."""
    items, slots = layer_rows(batch["present"])
    index = torch.as_tensor(slots, device=items.device)
    masks = batch["visible"][items, index][:, None].clone()
    garment = index > 0
    indicator = torch.zeros_like(masks)
    if garment.any():
        g_slots = [s for s in slots if s > 0]
        complete, ind = model.masks(batch["pgn"][items[garment]], masks[garment], g_slots)
        masks[garment] = complete.clamp(0, 1)
        indicator[garment] = ind.clamp(0, 1)
    front, back = model.normals(batch["image"])
    return items, slots, masks, indicator, front, back


def _per_row(values, items, index):
    """``values (B, X, K)`` -> the rows' columns ``(N, X)``."""
    return values[items, :, index]


class FrozenInputs:
    """:func:`predicted_inputs` item by item, each item's kept while they fit in ``limit_mb``.

    Valid while the generators are frozen: the field phases, whose steps never give them a
    gradient. An item is always computed alone, so its inputs do not depend on the batch it came
    in, and a resumed run gets the same bits as the uninterrupted one. In the demo they were a
    third of a field step (docs/net.md)."""

    def __init__(self, limit_mb):
        self.limit = int(limit_mb) << 20
        self.clear()

    def clear(self):
        """Forget every item's inputs (the generators are trained again)."""
        self.kept, self.bytes = {}, 0

    def __call__(self, model, batch):
        parts = []
        for b, key in enumerate(batch["id"]):
            part = self.kept.get(key)
            if part is None:
                _, slots, *tensors = predicted_inputs(model, one_item(batch, b))
                part = (slots, *tensors)
                size = sum(t.numel() * t.element_size() for t in tensors)
                if self.bytes + size <= self.limit:
                    self.kept[key] = part
                    self.bytes += size
            parts.append(part)
        device = batch["present"].device
        items = torch.as_tensor([b for b, part in enumerate(parts) for _ in part[0]], dtype=torch.long, device=device)
        slots = [k for part in parts for k in part[0]]
        masks, indicator, front, back = (torch.cat([part[n] for part in parts]) for n in range(1, 5))
        return items, slots, masks, indicator, front, back


def field_losses(model, batch, train_config, with_cov=False, with_igr=True, with_gif=True, inputs=None):
    """``(l_sdf, l_gif, l_igr, l_cov)`` on the predicted inputs of the frozen generators; a term
    not asked for (``with_igr``, ``with_gif``, ``with_cov``) is 0 and costs nothing. ``inputs``:
    what gives them (default :func:`predicted_inputs`; a :class:`FrozenInputs`)."""
    items, slots, masks, indicator, front, back = (inputs or predicted_inputs)(model, batch)
    index = torch.as_tensor(slots, device=items.device)
    calib = batch["calib"][items]
    features = model.encode_sdf(batch["image"][items], front[items], back[items], masks)
    def sdf(points):
        return model.query_sdf(features, calib, points, slots)

    if with_igr:
        s, grad_points = losses.layer_sdf_and_gradient(sdf, batch["sdf_points"][items])
    else:
        s = sdf(batch["sdf_points"][items])
    l_sdf = losses.sdf_loss(s, _per_row(batch["sdf_values"], items, index))
    l_gif = l_cov = l_igr = s.new_zeros(())
    if with_igr:
        s_surface, grad_surface = losses.layer_sdf_and_gradient(sdf, batch["surface_points"][items])
        own = batch["surface_slot"][items] == index[:, None]  # (N, S): a row's own surface samples
        weights = (train_config.igr_surface, train_config.igr_normal, train_config.igr_eikonal,
                   train_config.igr_zero)
        l_igr = losses.igr_loss(s_surface[own], grad_surface[own], batch["surface_normals"][items][own],
                                s.reshape(-1), grad_points.reshape(-1, 3), weights)
    garment = index > 0
    g_items, g_slots = items[garment], [k for k in slots if k > 0]
    if g_slots and (with_gif or with_cov):
        visible = batch["visible"][g_items, index[garment]][:, None]
        gif_features = model.encode_gif(visible, indicator[garment])
        if with_gif:
            h = model.query_gif(gif_features, calib[garment], batch["gif_points"][g_items], g_slots)
            l_gif = losses.gif_loss(h, _per_row(batch["gif_values"], g_items, index[garment]),
                                    train_config.gif_loss)
        if with_cov:
            with torch.no_grad():
                h_sdf = model.query_gif(gif_features, calib[garment], batch["sdf_points"][g_items], g_slots)
            b, p, k = batch["sdf_values"].shape
            s_all = _scatter(s, items, index, (b, p, k))
            h_all = _scatter(h_sdf, g_items, index[garment], (b, p, k), fill=1.0)
            l_cov = losses.covering_loss(s_all, h_all, batch["covers"], train_config.cov_lambda)
    return l_sdf, l_gif, l_igr, l_cov


def one_item(batch, item):
    """The batch narrowed to its item ``item`` (every tensor's row, every list's entry)."""
    return {key: (value[item:item + 1] if torch.is_tensor(value) else [value[item]]) for key, value in batch.items()}


def one_layer(batch, item, slot):
    """The batch narrowed to one item with one layer present (the authors' batch of 1, layer by
    layer): :func:`one_item`, ``present`` kept for ``slot`` only, its covers kept."""
    narrowed = one_item(batch, item)
    present = torch.zeros_like(narrowed["present"])
    present[0, slot] = narrowed["present"][0, slot]
    narrowed["present"] = present
    return narrowed


def _scatter(rows, items, index, shape, fill=0.0):
    """Rows ``(N, P)`` back into ``(B, P, K)`` (other slots ``fill``)."""
    out = rows.new_full(shape, fill)
    out = out.permute(0, 2, 1).index_put((items, index), rows).permute(0, 2, 1)
    return out


def _save(path, state):
    with atomic_path(path) as tmp:
        torch.save(state, tmp)


def load_checkpoint(path, device="cpu"):
    """A checkpoint read with ``weights_only=True``: tensors and plain data only; anything else
    is refused with a one-line error."""
    path = Path(path)
    if not path.exists():
        raise LgnprepError(f"{path}: no such checkpoint")
    try:
        state = torch.load(path, map_location=device, weights_only=True)
    except pickle.UnpicklingError as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise LgnprepError(f"{path}: refused: not a checkpoint of plain tensors and data ({first[:160]})")
    except (RuntimeError, EOFError, AttributeError, ValueError, OSError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise LgnprepError(f"{path}: damaged or truncated, not a complete checkpoint file ({first[:160]}); "
                           "train again or copy it again")
    problem = _checkpoint_problem(state)
    if problem:
        raise LgnprepError(f"{path}: not an lgn checkpoint: {problem}")
    return state


def _checkpoint_problem(state):
    """What an lgn checkpoint lacks (its ``config`` with the network sections, its ``model``
    weights), or None."""
    if not isinstance(state, dict):
        return f"expected a mapping, got {type(state).__name__}"
    missing = [key for key in ("config", "model") if key not in state]
    if missing:
        return f"missing {', '.join(missing)}"
    if not isinstance(state["config"], dict) or not isinstance(state["config"].get("model"), dict):
        return "its config has no 'model' section"
    return None


def load_weights(model, weights, path):
    """Load a checkpoint's ``model`` state dict into ``model``, or raise one line naming ``path``:
    tensors missing or unknown to the model, of another shape or type, or holding NaN or inf (a
    diverged run's weights predict nothing: every surface would be empty)."""
    check_state_dict(model.state_dict(), weights, f"{path}: its weights",
                     "not a checkpoint of this lgn (its config builds another model), or damaged")
    bad = [key for key, value in weights.items() if value.is_floating_point() and not torch.isfinite(value).all()]
    if bad:
        raise LgnprepError(f"{path}: {len(bad)} weight tensors hold NaN or inf (e.g. {quote(bad[0], 60)}): a "
                           "diverged or damaged checkpoint; train again")
    model.load_state_dict(weights)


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
            # a loss a phase does not compute is 0: a gap in the line, not a drop to the axis floor
            ax.plot(steps, np.where(values > 0, values, np.nan), label=key, linewidth=1)
    for phase in PHASES:
        first = [int(r["step"]) for r in rows if r["phase"] == phase]
        if first:
            ax.axvline(first[0], color="gray", linewidth=0.5)
            ax.text(first[0], 1, phase, fontsize=7)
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


def training_outfits(shards, data_config):
    """Outfit ids the run trains on (all but the held-out combinations; ``data.outfits`` if set)."""

    ids = data_config.outfits if data_config.outfits is not None else sorted(index_shards(shards))
    return split_outfits(ids, data_config.holdout_combinations)[0]


class Run:
    """A training run in a folder: model, optimiser, loader, and the state a resume restores."""

    def __init__(self, shards, config, out, device=None):
        self.config, self.out = config, Path(out)
        (self.out / "checkpoints").mkdir(parents=True, exist_ok=True)
        write_text(self.out / resolved_config("train"), yaml.safe_dump(config.net_dict(), sort_keys=False))
        self.device = pick_device(device or config.train.device)
        self.seed = config.train.seed
        torch.manual_seed(self.seed)
        data = config.data
        self.dataset = LayeredDataset(shards, data.sdf_points, data.gif_points, data.surface_points, self.seed,
                                      training_outfits(shards, data), exclude_views=tuple(data.holdout_views),
                                      azimuth_band=data.azimuth_band)
        if not len(self.dataset):
            raise LgnprepError(f"{shards}: no item to train on (check data.outfits, holdout_combinations and "
                               "holdout_views, azimuth_band)")
        self.model = LayeredGarmentNet(config.model).to(self.device)
        self.frozen_normals = config.train.normal_weights is not None
        if self.frozen_normals:
            load_normal_weights(self.model, config.train.normal_weights)
            for network in (self.model.normal_front, self.model.normal_back):
                network.requires_grad_(False)
        lr = config.train.lr
        # joint: one Adam over every trainable weight, one summed step per batch. authors: the masks
        # phase as joint; the field phases give each layer its own Adam, each holding the shared
        # encoder (theirs: sdf_trainer.py), stepped per item and layer: L1, then IGR, then (a
        # garment) the GIF with the GIF encoder and that garment's GIF decoder; the covering loss
        # (the paper's addition, not in their trainer) one more step per item over every decoder
        self.optimiser = torch.optim.Adam([p for p in self.model.parameters() if p.requires_grad], lr=lr)
        self.layer_optimisers = self.gif_optimisers = ()
        self.cov_optimiser = None
        if config.train.optimiser == "authors":
            encoder = list(self.model.sdf_encoder.parameters())
            gif_encoder = list(self.model.gif_encoder.parameters())
            self.layer_optimisers = [torch.optim.Adam(encoder + list(decoder.parameters()), lr=lr)
                                     for decoder in self.model.sdf_decoders]
            self.gif_optimisers = [torch.optim.Adam(gif_encoder + list(decoder.parameters()), lr=lr)
                                   for decoder in self.model.gif_decoders]
            self.cov_optimiser = torch.optim.Adam(encoder + list(self.model.sdf_decoders.parameters()), lr=lr)
        self.frozen_inputs = FrozenInputs(config.train.frozen_inputs_mb) if config.train.frozen_inputs_mb else None
        self.schedule = _schedule(config.train)
        self.total = sum(n for _, n in self.schedule)
        self.step = self.epoch = self.position = 0
        self.last = self.out / "checkpoints" / "last.pt"
        self.metrics = self.out / METRICS

    def resume(self, log):
        """Restore the last checkpoint, if any, and drop metrics rows written after it."""
        if self.last.exists():
            state = load_checkpoint(self.last, self.device)
            load_weights(self.model, state["model"], self.last)
            self.optimiser.load_state_dict(state["optimizer"])
            for optimiser, saved in zip(self._authors_optimisers(), state.get("authors_optimizers", [])):
                optimiser.load_state_dict(saved)
            self.step, self.epoch, self.position = state["step"], state["epoch"], state["position"]
            torch.set_rng_state(state["torch_rng"])
            log(f"resumed from {self.last} at step {self.step}")
        rows = []
        if self.metrics.exists():
            rows = [r for r in csv.DictReader(open(self.metrics)) if int(r["step"]) <= self.step]
        text = io.StringIO()
        writer = csv.DictWriter(text, COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
        write_text(self.metrics, text.getvalue())

    def epoch_order(self, epoch):
        """The batches of one epoch: a seeded permutation of the items, in batch-size chunks."""
        order = np.random.default_rng([self.seed, epoch]).permutation(len(self.dataset))
        size = self.config.data.batch_size
        return [order[k:k + size].tolist() for k in range(0, len(order), size)]

    def batches(self):
        """Batches forever from (epoch, position); the epoch also reseeds each item's samples."""
        while True:
            self.dataset.epoch = self.epoch
            remaining = self.epoch_order(self.epoch)[self.position:]
            loader = torch.utils.data.DataLoader(self.dataset, batch_sampler=remaining, collate_fn=collate,
                                                 num_workers=self.config.data.workers)
            for batch in loader:
                self.position += 1
                yield _to(batch, self.device)
            self.epoch, self.position = self.epoch + 1, 0

    def _authors_optimisers(self):
        return [*self.layer_optimisers, *self.gif_optimisers, *([self.cov_optimiser] if self.cov_optimiser else [])]

    def _update(self, optimiser, loss):
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    def authors_step(self, batch, phase):
        """The authors' scheme for one batch of the field phases (``train.optimiser: authors``):
        per item, per present layer, an L1 step, an IGR step and (a garment) a GIF step, each
        with that layer's own optimiser after encoding again; in the cov phase one covering step
        per item. Returns ``(loss, terms)``: the terms summed over the steps, the loss their
        weighted sum (as the joint step's)."""
        weights = self.config.train
        sums = dict.fromkeys(COLUMNS[3:-1], 0.0)
        for item in range(len(batch["present"])):
            for slot in torch.nonzero(batch["present"][item] > 0).flatten().tolist():
                layer = one_layer(batch, item, slot)
                l_sdf = field_losses(self.model, layer, weights, with_igr=False, with_gif=False)[0]
                self._update(self.layer_optimisers[slot], l_sdf)
                l_igr = field_losses(self.model, layer, weights, with_gif=False)[2]
                self._update(self.layer_optimisers[slot], weights.igr_weight * l_igr)
                sums["l_sdf"] += l_sdf.item()
                sums["l_igr"] += l_igr.item()
                if slot > 0:
                    l_gif = field_losses(self.model, layer, weights, with_igr=False)[1]
                    self._update(self.gif_optimisers[slot - 1], l_gif)
                    sums["l_gif"] += l_gif.item()
            if phase == "cov":
                l_cov = field_losses(self.model, one_item(batch, item), weights, with_cov=True, with_igr=False,
                                     with_gif=False)[3]
                if l_cov.requires_grad:
                    self._update(self.cov_optimiser, weights.cov_weight * l_cov)
                sums["l_cov"] += l_cov.item()
        terms = {k: torch.tensor(v) for k, v in sums.items()}
        loss = (terms["l_sdf"] + terms["l_gif"] + weights.igr_weight * terms["l_igr"]
                + weights.cov_weight * terms["l_cov"])
        return loss, terms

    def train_step(self, batch, phase):
        """One step of ``phase`` (a batch); returns ``(loss, terms, seconds)``."""
        start = time.perf_counter()
        if phase != "masks" and self.config.train.optimiser == "authors":
            self.model.train()
            loss, terms = self.authors_step(batch, phase)
            self.step += 1
            return loss, terms, time.perf_counter() - start
        self.model.train()
        zero = torch.zeros((), device=self.device)
        terms = dict.fromkeys(COLUMNS[3:-1], zero)
        weights = self.config.train
        if phase == "masks":
            if self.frozen_inputs is not None:
                self.frozen_inputs.clear()
            terms["l_mask"], terms["l_normal"] = mask_losses(self.model, batch, normals=not self.frozen_normals)
            loss = terms["l_mask"] + terms["l_normal"]
        else:
            terms["l_sdf"], terms["l_gif"], terms["l_igr"], terms["l_cov"] = field_losses(
                self.model, batch, weights, with_cov=(phase == "cov"), inputs=self.frozen_inputs)
            loss = (terms["l_sdf"] + terms["l_gif"] + weights.igr_weight * terms["l_igr"]
                    + weights.cov_weight * terms["l_cov"])
        self.optimiser.zero_grad(set_to_none=True)
        loss.backward()
        self.optimiser.step()
        self.step += 1
        return loss, {k: torch.as_tensor(v).detach() for k, v in terms.items()}, time.perf_counter() - start

    def checkpoint(self):
        state = {"step": self.step, "epoch": self.epoch, "position": self.position,
                 "model": self.model.state_dict(), "optimizer": self.optimiser.state_dict(),
                 "config": self.config.net_dict(), "torch_rng": torch.get_rng_state(), "slots": list(SLOTS),
                 "authors_optimizers": [o.state_dict() for o in self._authors_optimisers()]}
        _save(self.out / "checkpoints" / f"step-{self.step:06d}.pt", state)
        _save(self.last, state)


def train(shards, config, out, device=None, log=print, max_steps=None):
    """Run (or resume) the phases of the config; returns the path of the last checkpoint.

    ``config``: a :class:`~lgnprep.config.Config` or the path of a config file.
    """
    if not isinstance(config, Config):
        config = load_config(config)
    run = Run(shards, config, out, device)
    run.resume(log)
    log(f"training on {run.device}: {len(run.dataset)} items ({len(run.dataset.index)} outfits), {run.total} steps "
        + ", ".join(f"{name} {n}" for name, n in run.schedule))
    stop = run.total if max_steps is None else min(run.total, max_steps)
    every = config.train.checkpoint_every
    batches = run.batches()
    with open(run.metrics, "a", newline="") as handle, \
            Progress(max(0, stop - run.step), "steps", log, name="train") as progress:
        writer = csv.DictWriter(handle, COLUMNS)
        while run.step < stop:
            phase = _phase_at(run.schedule, run.step)
            loss, terms, seconds = run.train_step(next(batches), phase)
            writer.writerow({"step": run.step, "phase": phase, "loss": f"{loss.item():.6g}",
                             **{k: f"{float(v):.6g}" for k, v in terms.items()}, "seconds": f"{seconds:.4f}"})
            handle.flush()
            if run.step % every == 0 or run.step == stop:
                run.checkpoint()
                progress.log(f"step {run.step}/{run.total} {phase}: loss {loss.item():.4g} "
                             + ", ".join(f"{k[2:]} {float(v):.4g}" for k, v in terms.items()))
            progress.advance()
    loss_figure(run.metrics, run.out / LOSS_PICTURE)
    return run.last
