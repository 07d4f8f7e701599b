"""Pretrained weights from elsewhere: PIFuHD's normal networks (``lgn train --normal-weights``).

The authors of LGN start their front and back normal networks from PIFuHD's (``netF``,
``netB``: Pix2PixHD global generators, 3 -> 3 channels, 64 base filters, 4 downsamplings,
9 residual blocks, instance norm): the paper preset's generators have that structure, layer for
layer. PIFuHD's checkpoint is ``https://dl.fbaipublicfiles.com/pifuhd/checkpoints/pifuhd.pt``
(facebookresearch/pifuhd, CC BY-NC 4.0: non-commercial use only). lgn never downloads it: a
user who may use it under that licence passes its path. It is read with ``weights_only=True``
(tensors and plain data, plus the ``argparse.Namespace`` of its options): a pickle that would
run code is refused.
"""

import argparse
import pickle
from pathlib import Path

import torch

from lgnprep.errors import LgnprepError
from lgnprep.io.safety import quote

#: Where the two networks sit in a PIFuHD checkpoint (its full multi-level model), or in a
#: state dict of the coarse network alone.
PREFIXES = {"normal_front": ("netG.netF.model.", "netF.model."), "normal_back": ("netG.netB.model.", "netB.model.")}


def _read(path):
    path = Path(path)
    if not path.is_file():
        raise LgnprepError(f"{path}: no such weights file")
    try:
        with torch.serialization.safe_globals([argparse.Namespace]):
            state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as error:
        first = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise LgnprepError(f"{path}: refused: not a file of plain tensors and data ({first[:160]})") from None
    except (RuntimeError, EOFError, AttributeError, ValueError, OSError) as error:
        first = (str(error).strip().splitlines() or [type(error).__name__])[0]
        raise LgnprepError(f"{path}: damaged or not a PyTorch weights file ({first[:160]})") from None
    if isinstance(state, dict) and isinstance(state.get("model_state_dict"), dict):
        state = state["model_state_dict"]
    if not isinstance(state, dict):
        raise LgnprepError(f"{path}: expected a state dict, got {type(state).__name__}")
    return state


def check_state_dict(target, theirs, what, hint):
    """Raise one line (``what``: the file and the part, ``hint``: what to do) unless ``theirs``
    holds exactly the tensors of ``target`` (a model's state dict), each of its shape."""
    missing = [key for key in target if key not in theirs]
    unknown = [key for key in theirs if key not in target]
    if missing or unknown:
        raise LgnprepError(f"{what} does not match the model ({len(missing)} tensors missing, e.g. "
                           f"{quote((missing or ['-'])[0], 60)}; {len(unknown)} unknown, e.g. "
                           f"{quote((unknown or ['-'])[0], 60)}): {hint}")
    for key, value in theirs.items():
        if not torch.is_tensor(value) or value.shape != target[key].shape:
            shape = tuple(value.shape) if torch.is_tensor(value) else type(value).__name__
            raise LgnprepError(f"{what}: {quote(key, 60)}: shape {shape}, the model's is "
                               f"{tuple(target[key].shape)}: {hint}")


def _ours(key):
    """A Pix2PixHD generator key (``model.K...``, ``conv_block``) -> ours (``net.K...``, ``block``)."""
    return "net." + key.replace(".conv_block.", ".block.")


def load_normal_weights(model, path):
    """Load PIFuHD's ``netF`` and ``netB`` into ``model``'s normal networks; returns the number
    of tensors loaded. Raises naming the file and the first mismatch when a network is missing
    or its sizes are not the paper preset's (``generator_base`` 64, ``generator_down`` 4,
    ``generator_blocks`` 9)."""
    state = _read(path)
    loaded = 0
    for name, prefixes in PREFIXES.items():
        prefix = next((p for p in prefixes if any(k.startswith(p) for k in state)), None)
        if prefix is None:
            raise LgnprepError(f"{path}: no {name.replace('normal_', '')} normal network in it "
                               f"(looked for keys {' or '.join(p + '*' for p in prefixes)})")
        theirs = {_ours(k[len(prefix):]): v for k, v in state.items() if k.startswith(prefix)}
        network = getattr(model, name)
        target = network.state_dict()
        check_state_dict(target, theirs, f"{path}: its {name}", "the paper preset's sizes are needed")
        network.load_state_dict({k: v.to(target[k].dtype) for k, v in theirs.items()})
        loaded += len(theirs)
    return loaded
