"""The network of SPEC.md, thin: sizes come from the config's ``model`` section
(:class:`lgnprep.config.ModelConfig`; presets ``tiny`` and ``paper``).

Layer slots: one per kind of layer, so one decoder per layer kind (``SLOTS``,
:data:`lgnprep.categories.NET_SLOTS`): slot 0 is the body, then each garment category. An
outfit uses the slots of its categories.
"""

import torch
from torch import nn
from torch.nn import functional as F

from lgnprep.categories import N_LABELS, NET_SLOTS as SLOTS
from lgnprep.config import ModelConfig


def _block(cin, cout, stride=1):
    groups = 8 if cout % 8 == 0 else 1
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, 1), nn.GroupNorm(groups, cout), nn.ReLU(inplace=True))


class UNet(nn.Module):
    """Image-to-image network (mask generators, normal networks): a small U-Net."""

    def __init__(self, cin, cout, base=16, depth=3):
        super().__init__()
        self.down = nn.ModuleList()
        channels, c = [], cin
        for level in range(depth):
            width = base * 2 ** level
            self.down.append(nn.Sequential(_block(c, width, 1 if level == 0 else 2), _block(width, width)))
            channels.append(width)
            c = width
        self.up = nn.ModuleList()
        for level in reversed(range(depth - 1)):
            self.up.append(nn.Sequential(_block(c + channels[level], channels[level]), _block(channels[level], channels[level])))
            c = channels[level]
        self.head = nn.Conv2d(c, cout, 1)

    def forward(self, x):
        skips = []
        for stage in self.down:
            x = stage(x)
            skips.append(x)
        for stage, skip in zip(self.up, reversed(skips[:-1])):
            x = F.interpolate(x, size=skip.shape[-2:], mode="bilinear", align_corners=False)
            x = stage(torch.cat([x, skip], dim=1))
        return self.head(x)


class Hourglass(nn.Module):
    def __init__(self, width, depth):
        super().__init__()
        self.skip = _block(width, width)
        self.down = _block(width, width, 2)
        self.inner = Hourglass(width, depth - 1) if depth > 1 else _block(width, width)
        self.up = _block(width, width)

    def forward(self, x):
        skip = self.skip(x)
        y = self.up(self.inner(self.down(x)))
        return skip + F.interpolate(y, size=skip.shape[-2:], mode="bilinear", align_corners=False)


class StackedHourglass(nn.Module):
    """Stacked-hourglass image encoder (PIFu): features at 1/2 resolution, the last stack's."""

    def __init__(self, cin, width=32, stacks=4, depth=3):
        super().__init__()
        self.stem = nn.Sequential(_block(cin, width, 2), _block(width, width))
        self.stacks = nn.ModuleList([Hourglass(width, depth) for _ in range(stacks)])
        self.merge = nn.ModuleList([nn.Conv2d(width, width, 1) for _ in range(stacks)])

    def forward(self, x):
        x = self.stem(x)
        for hourglass, merge in zip(self.stacks, self.merge):
            x = x + merge(hourglass(x))
        return x


class Decoder(nn.Module):
    """Per-layer MLP: pixel-aligned feature + depth -> one value."""

    def __init__(self, cin, hidden=(128, 128, 64)):
        super().__init__()
        layers, c = [], cin
        for width in hidden:
            layers += [nn.Linear(c, width), nn.Softplus(beta=100)]
            c = width
        layers.append(nn.Linear(c, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x):
        return self.net(x).squeeze(-1)


def project(points, calib):
    """``points (B, P, 3)`` world -> calib coordinates ``(B, P, 3)`` (x, y in [-1, 1] on the image)."""
    return torch.einsum("bij,bpj->bpi", calib[:, :3, :3], points) + calib[:, None, :3, 3]


def sample_features(features, xy):
    """Bilinear pixel-aligned features ``(B, P, C)`` at image coordinates ``xy (B, P, 2)``."""
    sampled = F.grid_sample(features, xy[:, :, None, :], mode="bilinear", align_corners=False)
    return sampled[..., 0].transpose(1, 2)


class LayeredGarmentNet(nn.Module):
    """The whole network. ``config``: a :class:`~lgnprep.config.ModelConfig` (or its mapping)."""

    def __init__(self, config):
        super().__init__()
        if not isinstance(config, ModelConfig):
            config = ModelConfig.from_dict(config)
        k = len(SLOTS)
        width = config.width
        self.mask_generator = UNet(3 + N_LABELS, 2 * k, config.unet_base, config.unet_depth)
        self.normal_net = UNet(3, 6, config.unet_base, config.unet_depth)
        self.sdf_encoder = StackedHourglass(9, width, config.stacks, config.hourglass_depth)
        self.gif_encoder = StackedHourglass(N_LABELS + 1, width, config.gif_stacks, config.hourglass_depth)
        hidden = tuple(config.decoder_hidden)
        self.sdf_decoders = nn.ModuleList([Decoder(width + 1, hidden) for _ in range(k)])
        self.gif_decoders = nn.ModuleList([Decoder(width + 1, hidden) for _ in range(k - 1)])

    # image-to-image networks
    def masks(self, rgb, segmentation_onehot):
        """Logits of the complete masks ``(B, K, H, W)`` and indicator masks ``(B, K, H, W)``."""
        out = self.mask_generator(torch.cat([rgb, segmentation_onehot], dim=1))
        return out[:, : len(SLOTS)], out[:, len(SLOTS):]

    def normals(self, rgb, silhouette):
        """Front and back camera-space normals ``(B, 3, H, W)`` each, unit length."""
        out = self.normal_net(rgb * silhouette[:, None])
        front, back = F.normalize(out[:, :3], dim=1), F.normalize(out[:, 3:], dim=1)
        return front * silhouette[:, None], back * silhouette[:, None]

    # SDF subsystem
    def encode_sdf(self, rgb, normal_front, normal_back, complete):
        """Per-slot feature maps ``(B, K, C, h, w)`` from the masked image and normals."""
        b, k = complete.shape[:2]
        mask = complete[:, :, None]  # (B, K, 1, H, W): every slot in one encoder batch
        inputs = torch.cat([rgb[:, None] * mask, normal_front[:, None] * mask, normal_back[:, None] * mask], dim=2)
        features = self.sdf_encoder(inputs.flatten(0, 1))
        return features.unflatten(0, (b, k))

    def query_sdf(self, features, calib, points):
        """``s (B, P, K)`` in metres at world ``points (B, P, 3)``."""
        xyz = project(points, calib)
        half = 1.0 / calib[:, 0, :3].norm(dim=-1)  # metres per image unit
        depth = (xyz[..., 2:] / half[:, None, None])
        values = []
        for k, decoder in enumerate(self.sdf_decoders):
            feature = sample_features(features[:, k], xyz[..., :2])
            values.append(decoder(torch.cat([feature, depth], dim=-1)) * half[:, None])
        return torch.stack(values, dim=-1)

    # GIF subsystem
    def encode_gif(self, segmentation_onehot, indicator):
        b, k = indicator.shape[0], indicator.shape[1] - 1
        inputs = torch.cat([segmentation_onehot[:, None].expand(-1, k, -1, -1, -1), indicator[:, 1:, None]], dim=2)
        return self.gif_encoder(inputs.flatten(0, 1)).unflatten(0, (b, k))  # (B, K-1, C, h, w)

    def query_gif(self, features, calib, points):
        """``h (B, P, K)`` in (0, 1); the body's slot is 1."""
        xyz = project(points, calib)
        half = 1.0 / calib[:, 0, :3].norm(dim=-1)
        depth = xyz[..., 2:] / half[:, None, None]
        values = [torch.ones(points.shape[:2], device=points.device)]
        for k, decoder in enumerate(self.gif_decoders):
            feature = sample_features(features[:, k], xyz[..., :2])
            values.append(torch.sigmoid(decoder(torch.cat([feature, depth], dim=-1))))
        return torch.stack(values, dim=-1)
