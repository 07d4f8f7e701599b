"""The LGN network (SPEC.md; the paper's Sec. 4 and its authors' code, github ``alakhag/lgn``,
re-implemented here: that code carries no licence). Sizes come from the config's ``model``
section (:class:`lgnprep.config.ModelConfig`); its defaults are the authors' network, the
``tiny`` preset the same structure at small widths. ``docs/net.md`` has the module table.

* **Garment Mask generators** (one per garment category) and **Indicator Mask generators** (one
  per garment category): Pix2PixHD global generators, PGN colour image (3) + the layer's visible
  mask (1) -> its complete mask ``g'`` / its indicator mask ``ind`` (tanh);
* **Normal networks**, front and back: Pix2PixHD global generators, image (3) -> normals (3);
* **SDF subsystem**: per layer the image and both normal maps masked by the layer's mask
  (9 channels; the body's mask is the clothed silhouette) -> a stacked-hourglass encoder
  (PIFu's HGFilter) shared by all layers -> the last stack's features sampled at each point's
  projection, plus its depth -> one decoder per layer slot; SDF = ``1 - 2 sigmoid`` (bounded,
  metres) inside the image, 1 outside;
* **GIF subsystem**: per garment its visible mask and indicator mask (2 channels) -> its own
  hourglass encoder -> one decoder per garment slot on feature + depth + xyz; GIF = sigmoid
  inside the image, 0 outside.

Layer slots (``SLOTS`` = :data:`lgnprep.categories.NET_SLOTS`): slot 0 the body, then each
garment category; an outfit uses the slots of its layers.
"""

import math

import torch
from torch import nn
from torch.nn import functional as F

from lgnprep.categories import NET_SLOTS as SLOTS
from lgnprep.config import ModelConfig

GARMENT_SLOTS = SLOTS[1:]


def _groups(channels, groups):
    return math.gcd(channels, groups)


class ConvBlock(nn.Module):
    """PIFu's residual block: three 3x3 convolutions (out/2, out/4, out/4 channels, each after
    GroupNorm and ReLU) concatenated, plus the input (through a 1x1 convolution if the width changes)."""

    def __init__(self, cin, cout, groups):
        super().__init__()
        half, quarter = cout // 2, cout // 4
        self.conv1 = nn.Conv2d(cin, half, 3, padding=1, bias=False)
        self.conv2 = nn.Conv2d(half, quarter, 3, padding=1, bias=False)
        self.conv3 = nn.Conv2d(quarter, quarter, 3, padding=1, bias=False)
        self.norm1 = nn.GroupNorm(_groups(cin, groups), cin)
        self.norm2 = nn.GroupNorm(_groups(half, groups), half)
        self.norm3 = nn.GroupNorm(_groups(quarter, groups), quarter)
        self.skip = None if cin == cout else nn.Sequential(
            nn.GroupNorm(_groups(cin, groups), cin), nn.ReLU(True), nn.Conv2d(cin, cout, 1, bias=False))

    def forward(self, x):
        a = self.conv1(F.relu(self.norm1(x)))
        b = self.conv2(F.relu(self.norm2(a)))
        c = self.conv3(F.relu(self.norm3(b)))
        return torch.cat([a, b, c], dim=1) + (x if self.skip is None else self.skip(x))


class HourGlass(nn.Module):
    """One hourglass of ``depth`` levels: average-pool down, nearest-neighbour up."""

    def __init__(self, depth, width, groups):
        super().__init__()
        self.depth = depth
        self.upper = nn.ModuleList([ConvBlock(width, width, groups) for _ in range(depth)])
        self.lower_in = nn.ModuleList([ConvBlock(width, width, groups) for _ in range(depth)])
        self.lower_out = nn.ModuleList([ConvBlock(width, width, groups) for _ in range(depth)])
        self.bottom = ConvBlock(width, width, groups)

    def _level(self, level, x):
        upper = self.upper[level](x)
        lower = self.lower_in[level](F.avg_pool2d(x, 2, stride=2))
        lower = self._level(level - 1, lower) if level > 0 else self.bottom(lower)
        lower = self.lower_out[level](lower)
        return upper + F.interpolate(lower, scale_factor=2, mode="nearest")

    def forward(self, x):
        return self._level(self.depth - 1, x)


class HGFilter(nn.Module):
    """The stacked-hourglass image encoder: a 7x7 stride-2 convolution, ConvBlocks with an
    average pool (features at 1/4 of the input size), then ``stacks`` hourglasses with
    intermediate merges. Returns the last stack's ``(B, out, H/4, W/4)`` features."""

    def __init__(self, cin, width, stacks, depth, out, groups):
        super().__init__()
        quarter, half = width // 4, width // 2
        self.conv1 = nn.Conv2d(cin, quarter, 7, stride=2, padding=3)
        self.norm1 = nn.GroupNorm(_groups(quarter, groups), quarter)
        self.conv2 = ConvBlock(quarter, half, groups)
        self.conv3 = ConvBlock(half, half, groups)
        self.conv4 = ConvBlock(half, width, groups)
        self.hourglasses = nn.ModuleList([HourGlass(depth, width, groups) for _ in range(stacks)])
        self.tops = nn.ModuleList([ConvBlock(width, width, groups) for _ in range(stacks)])
        self.lasts = nn.ModuleList([nn.Conv2d(width, width, 1) for _ in range(stacks)])
        self.norms = nn.ModuleList([nn.GroupNorm(_groups(width, groups), width) for _ in range(stacks)])
        self.heads = nn.ModuleList([nn.Conv2d(width, out, 1) for _ in range(stacks)])
        self.back = nn.ModuleList([nn.Conv2d(width, width, 1) for _ in range(stacks - 1)])
        self.back_heads = nn.ModuleList([nn.Conv2d(out, width, 1) for _ in range(stacks - 1)])

    def forward(self, x):
        x = F.relu(self.norm1(self.conv1(x)))
        x = F.avg_pool2d(self.conv2(x), 2, stride=2)
        previous = self.conv4(self.conv3(x))
        for k, hourglass in enumerate(self.hourglasses):
            y = F.relu(self.norms[k](self.lasts[k](self.tops[k](hourglass(previous)))))
            head = self.heads[k](y)
            if k < len(self.hourglasses) - 1:
                previous = previous + self.back[k](y) + self.back_heads[k](head)
        return head


class SurfaceDecoder(nn.Module):
    """PIFu's MLP (1x1 convolutions): the input re-concatenated before every layer after the
    first, LeakyReLU between layers; returns the last layer's logit ``(B, P)``."""

    def __init__(self, cin, hidden):
        super().__init__()
        widths = [cin, *hidden, 1]
        self.layers = nn.ModuleList([nn.Linear(widths[k] + (cin if k else 0), widths[k + 1])
                                     for k in range(len(widths) - 1)])

    def forward(self, x):  # x (B, P, cin)
        y = x
        for k, layer in enumerate(self.layers):
            y = layer(y if k == 0 else torch.cat([y, x], dim=-1))
            if k < len(self.layers) - 1:
                y = F.leaky_relu(y)
        return y[..., 0]


class ResnetBlock(nn.Module):
    def __init__(self, width):
        super().__init__()
        self.block = nn.Sequential(
            nn.ReflectionPad2d(1), nn.Conv2d(width, width, 3), nn.InstanceNorm2d(width), nn.ReLU(True),
            nn.ReflectionPad2d(1), nn.Conv2d(width, width, 3), nn.InstanceNorm2d(width))

    def forward(self, x):
        return x + self.block(x)


class GlobalGenerator(nn.Module):
    """Pix2PixHD's global generator: 7x7 convolution, ``down`` stride-2 convolutions doubling the
    width, ``blocks`` residual blocks, as many transposed convolutions back, 7x7 convolution, tanh;
    instance norm without affine parameters. The input size must divide by ``2**down``."""

    def __init__(self, cin, cout, base, down, blocks):
        super().__init__()
        layers = [nn.ReflectionPad2d(3), nn.Conv2d(cin, base, 7), nn.InstanceNorm2d(base), nn.ReLU(True)]
        width = base
        for _ in range(down):
            layers += [nn.Conv2d(width, 2 * width, 3, stride=2, padding=1), nn.InstanceNorm2d(2 * width),
                       nn.ReLU(True)]
            width *= 2
        layers += [ResnetBlock(width) for _ in range(blocks)]
        for _ in range(down):
            layers += [nn.ConvTranspose2d(width, width // 2, 3, stride=2, padding=1, output_padding=1),
                       nn.InstanceNorm2d(width // 2), nn.ReLU(True)]
            width //= 2
        layers += [nn.ReflectionPad2d(3), nn.Conv2d(width, cout, 7), nn.Tanh()]
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x)


def project(points, calib):
    """``points (B, P, 3)`` world -> calib coordinates ``(B, P, 3)`` (x, y in [-1, 1] on the image)."""
    return torch.einsum("bij,bpj->bpi", calib[:, :3, :3], points) + calib[:, None, :3, 3]


def sample_features(features, xy, padding="border"):
    """Bilinear pixel-aligned features ``(B, P, C)`` at image coordinates ``xy (B, P, 2)``;
    ``padding``: off the pixel centres' grid (within half a pixel of the border, or outside),
    the border's features (the authors' ``libs/geometry.py: grid_sample`` clamps its corner
    indices) or zeros."""
    sampled = F.grid_sample(features, xy[:, :, None, :], mode="bilinear", padding_mode=padding, align_corners=False)
    return sampled[..., 0].transpose(1, 2)


def init_normal(module, std, zero_bias=True):
    """The authors' initialisation (PIFu's ``init_net``, Pix2PixHD's ``weights_init``): every
    convolution and linear weight ``N(0, std)``, batch-norm scales ``N(1, std)``; biases 0 with
    ``zero_bias`` (``init_net``; ``weights_init`` leaves a convolution's bias as it was)."""
    with torch.no_grad():
        for m in module.modules():
            if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d, nn.Linear, nn.Conv1d)):
                m.weight.normal_(0.0, std)
                if zero_bias and m.bias is not None:
                    m.bias.zero_()
            elif isinstance(m, nn.BatchNorm2d):
                m.weight.normal_(1.0, std)
                m.bias.zero_()


class LayeredGarmentNet(nn.Module):
    """The whole network; ``config``: a :class:`~lgnprep.config.ModelConfig` (or its mapping)."""

    def __init__(self, config):
        super().__init__()
        if not isinstance(config, ModelConfig):
            config = ModelConfig.from_dict(config)
        self.config = c = config

        def generator(cin, cout):
            return GlobalGenerator(cin, cout, c.generator_base, c.generator_down, c.generator_blocks)

        self.mask_generators = nn.ModuleDict({g: generator(4, 1) for g in GARMENT_SLOTS})
        self.indicator_generators = nn.ModuleDict({g: generator(4, 1) for g in GARMENT_SLOTS})
        self.normal_front = generator(3, 3)
        self.normal_back = generator(3, 3)
        self.sdf_encoder = HGFilter(9, c.width, c.stacks, c.hourglass_depth, c.feature_dim, c.norm_groups)
        self.gif_encoder = HGFilter(2, c.width, c.gif_stacks, c.hourglass_depth, c.feature_dim, c.norm_groups)
        hidden = tuple(c.decoder_hidden)
        self.sdf_decoders = nn.ModuleList([SurfaceDecoder(c.feature_dim + 1, hidden) for _ in SLOTS])
        self.gif_decoders = nn.ModuleList([SurfaceDecoder(c.feature_dim + 1 + 3, hidden) for _ in GARMENT_SLOTS])
        if c.init_std > 0:  # as theirs: the encoders and the generators; the decoders keep PyTorch's
            for generators in (self.mask_generators, self.indicator_generators):
                init_normal(generators, c.init_std, zero_bias=False)
            for module in (self.normal_front, self.normal_back, self.sdf_encoder, self.gif_encoder):
                init_normal(module, c.init_std)

    # image-to-image networks
    def masks(self, pgn, visible, slots):
        """Complete and indicator masks ``(N, 1, H, W)`` each, tanh outputs, of ``N`` garments:
        ``pgn (N, 3, H, W)``, ``visible (N, 1, H, W)``, ``slots``: each one's slot (>= 1)."""
        inputs = torch.cat([pgn, visible], dim=1)
        complete = torch.empty_like(visible)
        indicator = torch.empty_like(visible)
        for slot in sorted(set(slots)):
            rows = [n for n, s in enumerate(slots) if s == slot]
            name = SLOTS[slot]
            complete[rows] = self.mask_generators[name](inputs[rows])
            indicator[rows] = self.indicator_generators[name](inputs[rows])
        return complete, indicator

    def normals(self, image):
        """Front and back normal maps ``(B, 3, H, W)`` (tanh outputs) of ``image (B, 3, H, W)`` in [-1, 1]."""
        return self.normal_front(image), self.normal_back(image)

    # SDF subsystem
    def encode_sdf(self, image, normal_front, normal_back, mask):
        """Features ``(N, C, h, w)`` of ``N`` layers: each layer's image and normals masked by
        its mask ``(N, 1, H, W)`` (all ``(N, ., H, W)``)."""
        return self.sdf_encoder(torch.cat([image * mask, normal_front * mask, normal_back * mask], dim=1))

    def _point_inputs(self, features, calib, points):
        xyz = project(points, calib)
        inside = (xyz[..., 0].abs() < 1) & (xyz[..., 1].abs() < 1)
        depth = xyz[..., 2:] * self.config.depth_scale
        return sample_features(features, xyz[..., :2], self.config.feature_padding), depth, inside

    def query_sdf(self, features, calib, points, slots):
        """SDF ``(N, P)`` (metres, bounded by 1) of ``N`` layers at world ``points (N, P, 3)``;
        ``features`` from :meth:`encode_sdf`, ``calib (N, 4, 4)``, ``slots``: each layer's slot."""
        feature, depth, inside = self._point_inputs(features, calib, points)
        x = torch.cat([feature, depth], dim=-1)
        logits = torch.stack([self.sdf_decoders[s](x[n]) for n, s in enumerate(slots)])
        return torch.where(inside, 1 - 2 * torch.sigmoid(logits), torch.ones_like(logits))

    # GIF subsystem
    def encode_gif(self, visible, indicator):
        """Features ``(N, C, h, w)`` of ``N`` garments from their visible and indicator masks."""
        return self.gif_encoder(torch.cat([visible, indicator], dim=1))

    def query_gif(self, features, calib, points, slots):
        """GIF ``(N, P)`` in (0, 1) of ``N`` garments (slots >= 1) at world ``points (N, P, 3)``."""
        feature, depth, inside = self._point_inputs(features, calib, points)
        x = torch.cat([feature, depth, points], dim=-1)
        logits = torch.stack([self.gif_decoders[s - 1](x[n]) for n, s in enumerate(slots)])
        return torch.sigmoid(logits) * inside


def parameter_counts(model):
    """Parameters per module group, as ``docs/net.md`` tabulates them."""
    def count(module):
        return sum(p.numel() for p in module.parameters())

    return {
        "mask_generator": count(model.mask_generators[GARMENT_SLOTS[0]]),
        "indicator_generator": count(model.indicator_generators[GARMENT_SLOTS[0]]),
        "normal_net": count(model.normal_front),
        "sdf_encoder": count(model.sdf_encoder),
        "gif_encoder": count(model.gif_encoder),
        "sdf_decoder": count(model.sdf_decoders[0]),
        "gif_decoder": count(model.gif_decoders[0]),
        "total": count(model),
    }
