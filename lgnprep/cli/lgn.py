"""``lgn``: the trainer's command line (``info``, ``train``, ``infer``, ``eval``).

``lgn train SHARDS`` without ``--config`` picks a packaged preset by device: ``paper`` (the
paper-sized network) where CUDA is available, ``tiny`` on a CPU; the network sections of
``./lgnprep.yaml``, when present, override the preset key by key. The run goes to
``runs/<preset or config name>/`` and resumes there.
"""

import importlib.util
import json
import sys
from pathlib import Path

import numpy as np

from lgnprep import __version__
from lgnprep.categories import BODY, LABEL_RGB, NET_SLOTS
from lgnprep.cli.common import log, run_command, writes_into
from lgnprep.config import (DATASET_CONFIG, NET_SECTIONS, Config, dataset_config, load_config, PRESETS, merged,
                            preset_path)
from lgnprep.names import EVAL, LOSS_PICTURE, METRICS, RUNS_DIR, resolved_config
from lgnprep.errors import ConfigError, LgnprepError
from lgnprep.io.safety import is_regular_file, quote


def _info(_args):
    """Report what the trainer would run on."""
    if importlib.util.find_spec("torch") is None:
        log("torch: not installed (pip install 'lgnprep[net]', which pins torch==2.13.0)")
        return 1
    import torch

    log(f"torch {torch.__version__}")
    log(f"cuda available: {torch.cuda.is_available()}")
    if torch.cuda.is_available():
        log(f"device: {torch.cuda.get_device_name(0)}")
    log(f"cpu threads: {torch.get_num_threads()}")
    return 0


def net_config(config_arg, device=None, folder="."):
    """``(Config, name, description)`` of ``lgn train``'s network (module docstring)."""
    if config_arg is not None:
        path = preset_path(str(config_arg)) if str(config_arg) in PRESETS else Path(config_arg)
        return load_config(path), Path(path).stem, str(path)
    import torch

    cuda = (device or ("cuda" if torch.cuda.is_available() else "cpu")).startswith("cuda")
    name = "paper" if cuda else "tiny"
    config = load_config(preset_path(name))
    description = f"{preset_path(name)} (preset {name!r}: {'CUDA' if cuda else 'no CUDA'} here)"
    dataset = dataset_config(folder=folder)
    if dataset.source != "defaults":
        config = merged(config, dataset, NET_SECTIONS)
        description += f", overridden by ./{DATASET_CONFIG}"
    return config, name, description


def _train(args):
    from lgnprep.io.safety import read_yaml
    from lgnprep.net.train import train

    config, name, description = net_config(args.config, args.device)
    if args.normal_weights is not None:
        from dataclasses import replace

        from lgnprep.config import override

        config = replace(config, train=override(config.train, normal_weights=str(args.normal_weights)))
    out = args.out or Path(RUNS_DIR) / name
    previous = out / resolved_config("train")
    if previous.exists() and (out / "checkpoints" / "last.pt").exists():
        if read_yaml(previous, "run config") != json.loads(json.dumps(config.net_dict())):
            raise ConfigError(f"{out}: holds a run with another config ({previous}); pass --out for a new run")
    log(f"config: {description}")
    last = train(args.shards, config, out, device=args.device, max_steps=args.max_steps, log=log)
    log(f"read: {args.shards}/ (fields-*.h5, views-*.h5)")
    log(f"wrote: {last}; metrics {out / METRICS}; loss curve {out / LOSS_PICTURE}")
    log(f"resolved config: {out / resolved_config('train')}")
    return 0


def _read_image(path, mode):
    from PIL import Image

    if not Path(path).exists():
        raise LgnprepError(f"{path}: no such image")
    return np.asarray(Image.open(path).convert(mode))


def labels_from_png(segmentation):
    """A label image (mode L) as is; an RGB one in the LGN colours back to labels."""
    if segmentation.ndim == 2:
        return segmentation.astype(np.uint8)
    labels = np.full(segmentation.shape[:2], 255, np.uint8)
    for label, rgb in LABEL_RGB.items():
        labels[(segmentation == rgb).all(axis=-1)] = label
    if (labels == 255).any():
        raise LgnprepError("--seg: colours that are no segmentation label (expected the .pgn.png colours)")
    return labels


def _view_inputs(args):
    """``(rgb, segmentation, calib, outfit id or None)`` from ``--view SHARD:ID:K`` or from IMAGE
    and --seg (and --calib)."""
    if args.view:
        from lgnprep.render.stage import read_views

        try:
            shard, outfit_id, view = args.view.rsplit(":", 2)
            view = int(view)
        except ValueError:
            raise ConfigError(f"--view {args.view!r}: expected SHARD:OUTFIT_ID:VIEW")
        data = read_views(shard, outfit_id)
        if not 0 <= view < len(data["rgb"]):
            raise ConfigError(f"--view {args.view!r}: {shard} holds views 0..{len(data['rgb']) - 1} of {outfit_id}")
        calib = check_calib(data["calib"][view], f"{shard}: /outfits/{outfit_id}/views/calib[{view}]")
        return data["rgb"][view], data["segmentation"][view], calib, outfit_id
    if not args.image or not args.seg:
        raise ConfigError("give IMAGE and --seg SEG, or --view SHARD:OUTFIT_ID:VIEW")
    rgb = _read_image(args.image, "RGB")
    raw = _read_image(args.seg, "RGB")
    segmentation = labels_from_png(raw if not (raw[..., 0] == raw[..., 1]).all() else raw[..., 0])
    calib = _read_calib(args.calib) if args.calib else np.diag([1.0, -1.0, -1.0, 1.0])
    return rgb, segmentation, calib, None


def _read_calib(path):
    """A ``--calib`` file: a ``.npy`` 4x4 camera matrix of plain numbers (no pickle)."""
    if not is_regular_file(path):
        raise LgnprepError(f"--calib {path}: no such file (expected a .npy 4x4 camera matrix)")
    try:
        calib = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as error:
        raise LgnprepError(f"--calib {path}: not a .npy array of numbers ({str(error)[:120]})") from None
    return check_calib(calib, f"--calib {path}")


def check_calib(calib, source):
    """``calib`` as a ``(4, 4) float64`` camera matrix: finite, numeric and invertible (inference
    maps its grid back through the inverse), or an error naming ``source``."""
    calib = np.asarray(calib)
    if calib.shape != (4, 4) or not (np.issubdtype(calib.dtype, np.number) and not np.iscomplexobj(calib)):
        raise LgnprepError(f"{source}: a {calib.dtype} array of shape {calib.shape}, expected a 4x4 camera matrix "
                           "of real numbers (calib of a view shard)")
    calib = calib.astype(np.float64)
    if not np.isfinite(calib).all():
        raise LgnprepError(f"{source}: the camera matrix holds NaN or inf")
    if np.linalg.cond(calib) > 1e12:
        raise LgnprepError(f"{source}: the camera matrix is singular (no inverse maps the image back into space)")
    return calib


def _infer(args):
    from lgnprep.net.infer import infer, load_model, parse_covers, write_meshes

    categories = [BODY] + [c for c in args.layers.split(",") if c]
    unknown = [c for c in categories[1:] if c not in NET_SLOTS[1:]]
    if unknown:
        raise ConfigError(f"--layers {args.layers!r}: {quote(unknown[0])} is no garment category (expected "
                          f"{', '.join(NET_SLOTS[1:])})")
    model, config = load_model(args.checkpoint, args.device or "cpu")
    infer_config = Config.from_dict(config, f"{args.checkpoint}").infer
    rgb, segmentation, calib, outfit_id = _view_inputs(args)
    covers = parse_covers(args.covers, categories)
    meshes, _ = infer(model, rgb, segmentation, calib, categories, covers,
                      args.resolution or infer_config.resolution, infer_config.epsilon, args.device or "cpu")
    for path in write_meshes(args.out, meshes, categories, outfit_id):
        log(f"wrote {path}")
    return 0


def _eval(args):
    from lgnprep.io.atomic import write_text
    from lgnprep.net.evaluate import evaluate, format_report, over_seeds

    if len(args.pred) == 1:
        result = evaluate(args.pred[0], args.gt)
    else:  # runs of several training seeds: their mean and spread
        result = over_seeds({str(pred): evaluate(pred, args.gt) for pred in args.pred})
    log(format_report(result))
    out = Path(args.json) if args.json else Path(args.pred[0]) / EVAL
    write_text(out, json.dumps(result, indent=1))
    log(f"wrote {out}")
    return 0


def build_parser():
    import argparse

    parser = argparse.ArgumentParser(prog="lgn", description="Layered-Garment Net trainer.")
    parser.add_argument("--version", action="version", version=f"lgn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("info", help="torch version and the device training would use").set_defaults(run=_info)
    train = commands.add_parser("train", help="train on field + view shards")
    train.add_argument("shards", type=Path)
    train.add_argument("--config", help="tiny, paper, or a config file (default: paper on CUDA, tiny on a "
                                        f"CPU, with ./{DATASET_CONFIG}'s network sections over it)")
    train.add_argument("--out", type=Path, help=f"run folder, resumed if it has a checkpoint "
                                                f"(default {RUNS_DIR}/<config name>)")
    train.add_argument("--device", help="cpu or cuda (default: cuda when available)")
    train.add_argument("--max-steps", type=int, help="stop after this many steps (resume later)")
    train.add_argument("--normal-weights", type=Path,
                       help="PIFuHD's pifuhd.pt (CC BY-NC 4.0; never downloaded by lgn): its normal networks, "
                            "loaded and frozen as the authors start (the paper preset's sizes)")
    train.set_defaults(run=_train)
    writes_into(train, "out")
    infer = commands.add_parser("infer", help="layered meshes from one image")
    infer.add_argument("image", nargs="?", type=Path)
    infer.add_argument("--seg", type=Path, help="segmentation PNG (labels, or the .pgn.png colours)")
    infer.add_argument("--view", help="SHARD:OUTFIT_ID:VIEW instead of IMAGE and --seg")
    infer.add_argument("--calib", type=Path, help=".npy 4x4 camera for IMAGE (default: front, 1 m half-extent)")
    infer.add_argument("--layers", required=True, help="garment categories inside out, e.g. pant,shirt,coat")
    infer.add_argument("--covers", default="", help='e.g. "pant>shirt,coat>shirt" (the body is always covered)')
    infer.add_argument("--checkpoint", required=True, type=Path)
    infer.add_argument("--out", required=True, type=Path)
    infer.add_argument("--resolution", type=int)
    infer.add_argument("--device")
    infer.set_defaults(run=_infer)
    writes_into(infer, "out")
    evaluation = commands.add_parser("eval", help="P2S, Chamfer and penetration of predicted layers")
    evaluation.add_argument("pred", type=Path, nargs="+",
                            help="predicted layers; several folders (runs of different training seeds): "
                                 "their mean and spread")
    evaluation.add_argument("gt", type=Path, help="the ground-truth outfit folder")
    evaluation.add_argument("--json", type=Path, help=f"default: the first folder's {EVAL}")
    evaluation.set_defaults(run=_eval)
    return parser


def main(argv=None):
    return run_command(build_parser(), argv, "lgn")


if __name__ == "__main__":
    sys.exit(main())
