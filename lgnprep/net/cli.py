"""``lgn``: the trainer's command line."""

import argparse
import importlib.util
import sys
from pathlib import Path

import numpy as np

from lgnprep import __version__
from lgnprep.errors import LgnprepError


def _info(_args):
    """Report what the trainer would run on."""
    if importlib.util.find_spec("torch") is None:
        print("torch: not installed (pip install 'lgnprep[net]', which pins torch==2.13.0)")
        return 1
    import torch

    print(f"torch {torch.__version__}")
    print(f"cuda available: {torch.cuda.is_available()}")
    if torch.cuda.is_available():
        print(f"device: {torch.cuda.get_device_name(0)}")
    print(f"cpu threads: {torch.get_num_threads()}")
    return 0


def _train(args):
    from lgnprep.net.train import train

    last = train(args.shards, args.config, args.out, device=args.device, max_steps=args.max_steps,
                 log=lambda message: print(message, flush=True))
    print(f"checkpoint {last}; metrics {args.out / 'metrics.csv'}; loss curve {args.out / 'loss.png'}")
    return 0


def _read_image(path, mode):
    from PIL import Image

    from lgnprep.errors import LgnprepError

    if not Path(path).exists():
        raise LgnprepError(f"{path}: no such image")
    return np.asarray(Image.open(path).convert(mode))


def _labels_from_png(segmentation):
    """A label image (mode L) as is; an RGB one in the LGN colours back to labels."""
    from lgnprep.errors import LgnprepError
    from lgnprep.render.views import LABEL_RGB

    if segmentation.ndim == 2:
        return segmentation.astype(np.uint8)
    labels = np.full(segmentation.shape[:2], 255, np.uint8)
    for label, rgb in LABEL_RGB.items():
        labels[(segmentation == rgb).all(axis=-1)] = label
    if (labels == 255).any():
        raise LgnprepError("--seg: colours that are no segmentation label (expected the .pgn.png colours)")
    return labels


def _infer(args):
    from lgnprep.errors import LgnprepError
    from lgnprep.net.infer import infer, load_model, parse_covers, write_meshes

    model, config = load_model(args.checkpoint, args.device or "cpu")
    categories = ["body"] + [c for c in args.layers.split(",") if c]
    if args.view:
        from lgnprep.fields.shards import read_outfit
        from lgnprep.render.views import DATASETS

        try:
            shard, outfit_id, view = args.view.rsplit(":", 2)
            view = int(view)
        except ValueError:
            raise LgnprepError(f"--view {args.view!r}: expected SHARD:OUTFIT_ID:VIEW")
        data = read_outfit(shard, outfit_id, DATASETS, "views/")
        rgb, segmentation, calib = data["rgb"][view], data["segmentation"][view], data["calib"][view]
    else:
        if not args.image or not args.seg:
            raise LgnprepError("give IMAGE and --seg SEG, or --view SHARD:OUTFIT_ID:VIEW")
        rgb = _read_image(args.image, "RGB")
        raw = _read_image(args.seg, "RGB")
        segmentation = _labels_from_png(raw if not (raw[..., 0] == raw[..., 1]).all() else raw[..., 0])
        calib = np.load(args.calib) if args.calib else np.diag([1.0, -1.0, -1.0, 1.0])
    covers = parse_covers(args.covers, categories)
    resolution = args.resolution or config.get("infer", {}).get("resolution", 64)
    epsilon = config.get("infer", {}).get("epsilon", 1e-3)
    meshes, _ = infer(model, rgb, segmentation, np.asarray(calib, np.float64), categories, covers,
                      resolution, epsilon, args.device or "cpu")
    for path in write_meshes(args.out, meshes, categories):
        print(f"wrote {path}")
    return 0


def _eval(args):
    from lgnprep.net.evaluate import main as evaluate_main

    return evaluate_main(args)


def main(argv=None):
    parser = argparse.ArgumentParser(prog="lgn", description="Layered-Garment Net trainer.")
    parser.add_argument("--version", action="version", version=f"lgn {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    commands.add_parser("info", help="torch version and the device training would use").set_defaults(
        run=_info
    )
    train = commands.add_parser("train", help="train on field + view shards")
    train.add_argument("shards", type=Path)
    train.add_argument("--config", required=True, type=Path, help="pipelines/tiny.yaml or paper.yaml")
    train.add_argument("--out", required=True, type=Path, help="run folder (resumes if it has a checkpoint)")
    train.add_argument("--device", help="cpu or cuda (default: cuda when available)")
    train.add_argument("--max-steps", type=int, help="stop after this many steps (resume later)")
    train.set_defaults(run=_train)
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
    evaluation = commands.add_parser("eval", help="P2S, Chamfer and penetration of predicted layers")
    evaluation.add_argument("pred", type=Path)
    evaluation.add_argument("gt", type=Path, help="the ground-truth outfit folder")
    evaluation.add_argument("--json", type=Path)
    evaluation.set_defaults(run=_eval)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except LgnprepError as error:
        print(f"lgn {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
