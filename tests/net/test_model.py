"""The paper configuration is the authors' network (alakhag/lgn), its losses and its schedule."""

import pytest
import torch

from lgnprep.config import Config, ModelConfig, load_config, preset_path
from lgnprep.net.model import ConvBlock, LayeredGarmentNet, parameter_counts

#: The authors' modules, counted on their code (issue 17): HGFilter on 9 and on 2 input channels,
#: SurfaceClassifier 257-512-256-128-1 and 260-512-256-128-1, Pix2PixHD global generators 4 -> 1
#: (mask and indicator completers) and 3 -> 3 (normal networks).
AUTHORS = {"sdf_encoder": 14_439_680, "gif_encoder": 14_417_728, "sdf_decoder": 395_394, "gif_decoder": 398_085,
           "mask_generator": 182_440_129, "indicator_generator": 182_440_129, "normal_net": 182_443_267}


def _unused_in_theirs(encoder):
    """Their ConvBlock makes a GroupNorm (bn4) also when its input and output widths agree, and
    never uses it there: 2 x width parameters per such block that our encoder does not carry."""
    return sum(2 * block.conv1.in_channels for block in encoder.modules()
               if isinstance(block, ConvBlock) and block.skip is None)


@pytest.fixture(scope="module")
def paper():
    with torch.device("meta"):  # about 2.2 billion parameters: counted, never allocated
        return LayeredGarmentNet(load_config(preset_path("paper")).model)


def test_paper_modules_have_the_authors_parameter_counts(paper):
    counts = parameter_counts(paper)
    for module in ("sdf_decoder", "gif_decoder", "mask_generator", "indicator_generator", "normal_net"):
        assert counts[module] == AUTHORS[module], module
    assert _unused_in_theirs(paper.sdf_encoder) == 16_640
    assert counts["sdf_encoder"] + _unused_in_theirs(paper.sdf_encoder) == AUTHORS["sdf_encoder"]
    assert counts["gif_encoder"] + _unused_in_theirs(paper.gif_encoder) == AUTHORS["gif_encoder"]
    assert len(paper.mask_generators) == len(paper.indicator_generators) == 5
    assert len(paper.sdf_decoders) == 6 and len(paper.gif_decoders) == 5
    expected = (10 * AUTHORS["mask_generator"] + 2 * AUTHORS["normal_net"] + counts["sdf_encoder"]
                + counts["gif_encoder"] + 6 * AUTHORS["sdf_decoder"] + 5 * AUTHORS["gif_decoder"])
    assert counts["total"] == expected and 2.2e9 < expected < 2.25e9


def _small(**changes):
    """The paper's structure (4 stacks of depth-2 hourglasses, 9 residual blocks, 4 downsamplings)
    at small widths."""
    base = dict(width=32, feature_dim=32, decoder_hidden=[32, 16, 8], generator_base=4)
    return ModelConfig.from_dict({**base, **changes})


def test_decoder_outputs_are_bounded_as_theirs():
    torch.manual_seed(0)
    model = LayeredGarmentNet(_small(stacks=1, gif_stacks=1, generator_blocks=1))
    features = torch.randn(2, 32, 16, 16) * 1e3  # logits far beyond any SDF: still bounded
    calib = torch.eye(4)[None].expand(2, -1, -1)
    points = torch.cat([torch.rand(2, 500, 3) * 1.8 - 0.9, torch.rand(2, 50, 3) + 1.5], dim=1)  # 50 off the image
    s = model.query_sdf(features, calib, points, [0, 3])
    assert (s >= -1).all() and (s <= 1).all() and (s[:, 500:] == 1).all()  # 1 - 2 sigmoid, 1 outside
    h = model.query_gif(features, calib, points, [1, 3])
    assert (h >= 0).all() and (h <= 1).all() and (h[:, 500:] == 0).all()


def test_one_step_of_each_phase_of_the_paper_structure(tmp_path):
    """Forward and backward of every phase on a 64-px analytic outfit, on the CPU."""
    pytest.importorskip("pyrender")
    from lgnprep.fields.stage import sample_fields
    from lgnprep.net.train import Run
    from lgnprep.render.stage import render_views
    from tests.reference import sleeve_outfit_layers, write_outfit

    write_outfit(tmp_path / "outfits", "o0000_rest", sleeve_outfit_layers())
    sample_fields(tmp_path / "outfits", tmp_path / "shards", config={
        "surface_count": 512, "gif_count": 512, "boundary_count": 64, "remesh_resolution": 40,
        "gif_resolution": 20}, log=lambda m: None)
    render_views(tmp_path / "outfits", tmp_path / "shards", config={"views": 1, "size": 64}, log=lambda m: None)
    config = Config.from_dict({"model": _small().as_dict(), "data": {
        "sdf_points": 256, "gif_points": 128, "surface_points": 128, "batch_size": 1, "workers": 0}})
    run = Run(tmp_path / "shards", config, tmp_path / "run")
    batch = next(run.batches())
    for phase, trained in (("masks", "mask_generators"), ("fields", "sdf_decoders"), ("cov", "gif_encoder")):
        before = {k: v.clone() for k, v in getattr(run.model, trained).state_dict().items()}
        loss, terms, _ = run.train_step(batch, phase)
        assert torch.isfinite(loss), phase
        after = getattr(run.model, trained).state_dict()
        assert any(not torch.equal(before[k], after[k]) for k in before), (phase, trained)
        if phase == "cov":
            assert terms["l_cov"] >= 0 and terms["l_gif"] > 0
    # the frozen generators do not move in the field phases
    generator = {k: v.clone() for k, v in run.model.mask_generators.state_dict().items()}
    run.train_step(batch, "fields")
    assert all(torch.equal(generator[k], v) for k, v in run.model.mask_generators.state_dict().items())


def _their_grid_sample(image, uv):
    """The authors' bilinear sampling (``libs/geometry.py: grid_sample``), written out again:
    the four corner pixels' indices clamped to the image, the weights from the unclamped ones."""
    n, c, height, width = image.shape
    x = (uv[..., 0] + 1) / 2 * width - 0.5
    y = (uv[..., 1] + 1) / 2 * height - 0.5
    x0, y0 = torch.floor(x), torch.floor(y)
    out = 0
    for dx, dy in ((0, 0), (1, 0), (0, 1), (1, 1)):
        xi, yi = x0 + dx, y0 + dy
        weight = (1 - (x - xi).abs()) * (1 - (y - yi).abs())
        index = (yi.clamp(0, height - 1) * width + xi.clamp(0, width - 1)).long()
        values = torch.gather(image.view(n, c, -1), 2, index.view(n, 1, -1).expand(n, c, -1))
        out = out + values * weight.view(n, 1, -1)
    return out.transpose(1, 2)


def test_features_near_and_off_the_border_are_the_authors_clamped_ones():
    from lgnprep.net.model import sample_features

    generator = torch.Generator().manual_seed(0)
    features = torch.randn(2, 5, 8, 8, generator=generator, dtype=torch.float64)
    xy = torch.rand(2, 300, 2, generator=generator, dtype=torch.float64) * 2.4 - 1.2  # some off the image
    ours = sample_features(features, xy)
    assert torch.allclose(ours, _their_grid_sample(features, xy), atol=1e-12)
    border = xy.abs().max(dim=-1).values > 1 - 1 / 8  # within half a pixel of the border or outside
    zeros = sample_features(features, xy, padding="zeros")
    assert not torch.allclose(zeros[border], ours[border])
    assert torch.allclose(zeros[~border], ours[~border], atol=1e-12)


def test_encoders_and_generators_start_from_the_authors_normal_init():
    from lgnprep.config import ModelConfig
    from lgnprep.net.model import LayeredGarmentNet

    torch.manual_seed(0)
    sizes = dict(width=16, stacks=1, gif_stacks=1, hourglass_depth=1, feature_dim=16, norm_groups=8,
                 decoder_hidden=[32, 16, 8], generator_base=8, generator_down=2, generator_blocks=1)
    model = LayeredGarmentNet(ModelConfig(**sizes))
    for module in (model.sdf_encoder, model.gif_encoder, model.normal_front, model.mask_generators["shirt"]):
        weights = torch.cat([m.weight.flatten() for m in module.modules()
                             if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d))])
        assert abs(weights.std().item() - 0.02) < 0.002 and abs(weights.mean().item()) < 0.002
    assert all(m.bias is None or not m.bias.any() for m in model.sdf_encoder.modules()
               if isinstance(m, torch.nn.Conv2d))
    decoder = torch.cat([p.flatten() for p in model.sdf_decoders[0].parameters()])
    assert decoder.std().item() > 0.05  # PyTorch's default, as theirs (their decoders sit in a plain dict)
    default = LayeredGarmentNet(ModelConfig(**sizes, init_std=0.0))  # PyTorch's: uniform, 1/sqrt(fan-in)
    fan_in = default.sdf_encoder.conv1.weight[0].numel()
    bound = 1 / fan_in ** 0.5
    assert abs(default.sdf_encoder.conv1.weight.std().item() - bound / 3 ** 0.5) < 0.2 * bound


def _pifuhd_checkpoint(path, model, scale=1.0):
    """A file laid out as PIFuHD's pifuhd.pt: ``opt`` (an argparse.Namespace) and the multi-level
    model's state, the coarse network's ``netF`` / ``netB`` Pix2PixHD generators inside
    (``model.K...``, ``conv_block``), built here from ``model``'s own generators."""
    import argparse

    state = {}
    for ours, theirs in (("normal_front", "netG.netF.model."), ("normal_back", "netG.netB.model.")):
        for key, value in getattr(model, ours).state_dict().items():
            state[theirs + key[len("net."):].replace(".block.", ".conv_block.")] = value * scale
    state["netG.image_filter.conv1.weight"] = torch.zeros(1)  # the rest of PIFuHD's model
    torch.save({"opt": argparse.Namespace(loadSize=1024), "model_state_dict": state}, path)


def test_pifuhd_normal_networks_load_into_the_generators_and_stay_frozen(tmp_path):
    from lgnprep.errors import LgnprepError
    from lgnprep.net.weights import load_normal_weights

    sizes = dict(width=16, stacks=1, gif_stacks=1, hourglass_depth=1, feature_dim=16, norm_groups=8,
                 decoder_hidden=[32, 16, 8], generator_base=8, generator_down=2, generator_blocks=1)
    torch.manual_seed(1)
    donor = LayeredGarmentNet(ModelConfig(**sizes))
    _pifuhd_checkpoint(tmp_path / "pifuhd.pt", donor, scale=1.5)
    model = LayeredGarmentNet(ModelConfig(**sizes))
    assert load_normal_weights(model, tmp_path / "pifuhd.pt") == 2 * len(donor.normal_front.state_dict())
    image = torch.rand(1, 3, 32, 32) * 2 - 1
    with torch.no_grad():
        for ours, theirs in ((model.normal_front, donor.normal_front), (model.normal_back, donor.normal_back)):
            for p in theirs.parameters():
                p.mul_(1.5)
            assert torch.allclose(ours(image), theirs(image), atol=1e-6)
    other = LayeredGarmentNet(ModelConfig(**dict(sizes, generator_blocks=2)))
    with pytest.raises(LgnprepError, match="pifuhd.pt: its normal_front does not match .* paper preset"):
        load_normal_weights(other, tmp_path / "pifuhd.pt")
    wider = LayeredGarmentNet(ModelConfig(**dict(sizes, generator_base=16)))
    with pytest.raises(LgnprepError, match="shape .* paper preset"):
        load_normal_weights(wider, tmp_path / "pifuhd.pt")


def test_a_weights_file_that_would_run_code_is_refused(tmp_path):
    import os
    import pickle

    from lgnprep.errors import LgnprepError
    from lgnprep.net.weights import load_normal_weights

    marker = tmp_path / "ran"

    class Payload:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    with open(tmp_path / "evil.pt", "wb") as handle:
        pickle.dump({"model_state_dict": Payload()}, handle)
    model = LayeredGarmentNet(ModelConfig(width=16, stacks=1, gif_stacks=1, hourglass_depth=1, feature_dim=16,
                                          norm_groups=8, decoder_hidden=[8], generator_base=8, generator_down=2,
                                          generator_blocks=1))
    with pytest.raises(LgnprepError, match="evil.pt: (refused|damaged)"):
        load_normal_weights(model, tmp_path / "evil.pt")
    assert not marker.exists()
    with pytest.raises(LgnprepError, match="no such weights file"):
        load_normal_weights(model, tmp_path / "absent.pt")
