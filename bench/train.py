"""Training iterations per second and peak memory: the tiny config on the CPU, the paper-sized one
on a CUDA GPU where there is one (skipped otherwise), each phase measured separately, on an
analytic outfit (sphere body in two open tubes) rendered at the config's view size.

    .venv/bin/python bench/train.py [--steps 20] [--paper-size 512]
"""

import argparse
import resource
import tempfile
import time
from pathlib import Path

import torch

from lgnprep.config import load_config


def make_shards(root, size):
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
    from lgnprep.fields.stage import sample_fields
    from lgnprep.render.stage import render_views
    from tests.reference import sleeve_outfit_layers, write_outfit

    write_outfit(root / "outfits", "o0000_rest", sleeve_outfit_layers())
    sample_fields(root / "outfits", root / "shards", config={"surface_count": 20480, "gif_count": 20480,
                  "remesh_resolution": 96, "gif_resolution": 48}, log=lambda m: None)
    render_views(root / "outfits", root / "shards", config={"views": 4, "size": size}, log=lambda m: None)
    return root / "shards"


def measure(config_path, shards, device, steps):
    from lgnprep.net.data import LayeredDataset, collate, prepare
    from lgnprep.net.model import LayeredGarmentNet
    from lgnprep.net.train import field_losses, mask_losses

    config = load_config(config_path)
    data = config.data
    dataset = LayeredDataset(shards, data.sdf_points, data.gif_points, data.surface_points)
    batch = collate([dataset[k % len(dataset)] for k in range(data.batch_size)])
    batch = prepare(batch, device)
    model = LayeredGarmentNet(config.model).to(device)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-4)
    parameters = sum(p.numel() for p in model.parameters())
    results = {}
    for phase, loss_fn in (("masks", lambda: sum(mask_losses(model, batch))),
                           ("fields", lambda: sum(field_losses(model, batch, config.train))),
                           ("cov", lambda: sum(field_losses(model, batch, config.train, with_cov=True)))):
        for k in range(steps + 2):  # two warm-up steps
            if k == 2:
                if device.type == "cuda":
                    torch.cuda.synchronize()
                start = time.perf_counter()
            loss = loss_fn()
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
        if device.type == "cuda":
            torch.cuda.synchronize()
        results[phase] = steps / (time.perf_counter() - start)
    if device.type == "cuda":
        peak = torch.cuda.max_memory_allocated() / 2 ** 20
    else:
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return parameters, results, peak


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        shards = make_shards(Path(tmp) / "tiny", 64)
        parameters, rates, peak = measure("pipelines/tiny.yaml", shards, torch.device("cpu"), args.steps)
        print(f"tiny on cpu ({torch.get_num_threads()} threads, {parameters / 1e6:.2f} M parameters, batch "
              f"{load_config('pipelines/tiny.yaml').data.batch_size}): "
              + ", ".join(f"{k} {v:.2f} it/s" for k, v in rates.items()) + f"; peak memory {peak:.0f} MB (RSS)")
        if torch.cuda.is_available():
            shards = make_shards(Path(tmp) / "paper", 512)
            parameters, rates, peak = measure("pipelines/paper.yaml", shards, torch.device("cuda"), args.steps)
            print(f"paper on {torch.cuda.get_device_name(0)} ({parameters / 1e6:.1f} M parameters): "
                  + ", ".join(f"{k} {v:.2f} it/s" for k, v in rates.items()) + f"; peak GPU memory {peak:.0f} MB")
        else:
            print("paper config: no CUDA GPU here, skipped")


if __name__ == "__main__":
    main()
