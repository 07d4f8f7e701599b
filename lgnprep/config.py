"""One typed config: a dataclass per section, loaded and checked in one place.

A config file (``pipelines/demo.yaml``, a dataset's ``lgnprep.yaml``, a network preset) is a
YAML mapping of sections::

    seed: 0
    workers: 2
    garments: {count: 1, spacing: 0.015}
    combine: {poses: 7, count: 10}
    sample_fields: {...}    render_views: {...}
    model: {...}   data: {...}   train: {...}   infer: {...}

Every section is optional (its dataclass gives the defaults, the paper's values); an unknown
section or key, or a value of the wrong type, is refused with one line naming the file, the
section and the key. The stage commands, ``lgnprep run`` and ``lgn`` all take their defaults
from these dataclasses; a command's flags override the file, which overrides the defaults.

In a dataset folder (the current directory) ``lgnprep.yaml``, when present, is the config
every command reads (:data:`DATASET_CONFIG`); ``--config FILE`` names another.
"""

import dataclasses
import os
import types
import typing
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from pathlib import Path


from lgnprep.conventions import GIF_DELTA, W_H
from lgnprep.errors import ConfigError, LgnprepError
from lgnprep.io import safety

#: The dataset-level config a command reads from the current directory, when present.
DATASET_CONFIG = "lgnprep.yaml"
#: Packaged network presets (``lgnprep/presets/<name>.yaml``).
PRESETS = ("tiny", "paper")
#: The training schemes of ``train.optimiser`` (lgnprep/net/train.py).
OPTIMISERS = ("joint", "authors")
#: How pixel-aligned features are read where a point projects off the image (``model.feature_padding``).
FEATURE_PADDINGS = ("border", "zeros")


class _Section:
    """Mixin of the section dataclasses: typed construction from a mapping."""

    @classmethod
    def from_dict(cls, data, where=None):
        """Build from a mapping, checking every key and type; ``where`` prefixes errors."""
        return _build(cls, data, where or cls.SECTION)

    def as_dict(self):
        return asdict(self)


def _type_name(kind):
    if kind is type(None):
        return "null"
    if isinstance(kind, type):
        return kind.__name__
    return str(kind).replace("typing.", "")


def _coerce(value, kind, where):
    """``value`` checked against the annotation ``kind``; ints are accepted for floats."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        for option in typing.get_args(kind):
            try:
                return _coerce(value, option, where)
            except ConfigError:
                continue
        raise ConfigError(f"{where}: expected {_type_name(kind)}, got {safety.quote(value)} ({type(value).__name__})")
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {safety.quote(value)} ({type(value).__name__})")
        (item,) = typing.get_args(kind)[:1] or (typing.Any,)
        items = [_coerce(v, item, f"{where}[{k}]") for k, v in enumerate(value)]
        return items if origin is list else tuple(items)
    if kind is typing.Any:
        return value
    if dataclasses.is_dataclass(kind):
        return _build(kind, value, where)
    if kind is type(None):
        if value is None:
            return None
    elif kind is bool:
        if isinstance(value, bool):
            return value
    elif kind is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif kind is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif isinstance(value, kind):
        return value
    raise ConfigError(f"{where}: expected {_type_name(kind)}, got {safety.quote(value)} ({type(value).__name__})")


def _build(cls, data, where):
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a mapping of keys, got {safety.quote(data)}")
    hints = typing.get_type_hints(cls)
    known = [f.name for f in fields(cls)]
    unknown = [k for k in data if k not in known]
    if unknown:
        raise ConfigError(f"{where}: unknown keys {safety.quote(', '.join(map(str, unknown)))[1:-1]} "
                          f"(known: {', '.join(known)})")
    values = {key: _coerce(value, hints[key], f"{where}: key {key!r}") for key, value in data.items()}
    instance = cls(**values)
    check = getattr(instance, "check", None)
    if check:
        check(where)
    return instance


def _positive(where, **values):
    for key, value in values.items():
        if value is not None and value <= 0:
            raise ConfigError(f"{where}: key {key!r}: must be positive, got {value!r}")


def _origin(where, key, value):
    """Where a value came from, for its message: ``--poses 9`` for a flag (``override``'s
    ``flags of ...``), else ``FILE: section 'combine': key 'poses': 9``."""
    if where.startswith("flags of "):
        shown = ",".join(value) if isinstance(value, list) else value
        return f"--{key.replace('_', '-')} {shown}"
    return f"{where}: key {key!r}: {value!r}"


def _within(where, **ranges):
    """Each ``key=(value, low, high)`` must satisfy ``low <= value <= high`` (the allowed range
    is in the message): counts and sizes that would ask for terabytes are refused at load."""
    for key, (value, low, high) in ranges.items():
        if value is not None and not low <= value <= high:
            raise ConfigError(f"{where}: key {key!r}: {value!r} is outside the allowed range [{low:g}, {high:g}]")


#: Ceilings of the counts and sizes a config may ask for (each about 100x the paper's value).
MAX_SAMPLES = 5_000_000
MAX_GRID = 1024
MAX_IMAGE = 4096


@dataclass(frozen=True)
class GarmentsConfig(_Section):
    """``lgnprep garments synth``: procedural garments on the anny body."""

    SECTION: typing.ClassVar[str] = "garments"
    count: int = 1  # garments per variant (12 variants)
    spacing: float = 0.01  # m, grid spacing of the cut's offset surface
    drape: bool = True  # cut each garment from its pattern and drape it (False: the offset shells)
    edge: float = 0.02  # m, edge length of the cloth mesh
    drape_seconds: float = 3.0  # most simulated seconds a drape may take to settle
    # garments draped together in one model, laid apart (the CPU's cost is in kernel launches,
    # shared: six drapes in one model cost about two alone; docs/garments.md)
    drape_batch: int = 6
    # every category drawn by pattern programs from the body's measurements, sewn and draped
    # (lgnprep.garments.design; issue 40), or "shell": cut from the offset shell and laid flat
    patterns: str = "designed"

    def check(self, where):
        if self.patterns not in ("shell", "designed"):
            raise ConfigError(f"{where}.patterns: {self.patterns!r}: expected shell or designed")
        _positive(where, count=self.count, spacing=self.spacing)
        _within(where, count=(self.count, 1, 10_000), spacing=(self.spacing, 0.002, 0.1),
                edge=(self.edge, 0.005, 0.1), drape_seconds=(self.drape_seconds, 0.1, 60.0),
                drape_batch=(self.drape_batch, 1, 64))


@dataclass(frozen=True)
class CombineConfig(_Section):
    """``lgnprep combine``: layered, posed, corrected outfits."""

    SECTION: typing.ClassVar[str] = "combine"
    poses: typing.Union[int, list[str]] = 7  # the first N poses of the library, or names
    count: int = 10  # garment combinations, each in every pose
    body_params: str = "default"  # 'default', 'random' (per combination) or gender=G,age=A,...
    clearance: float = 0.003  # m between a layer and each layer it covers
    rules: typing.Optional[str] = None  # combination rules YAML (None: the shipped rules)
    max_iterations: int = 60
    rings: int = 6  # smoothing rings of the correction
    preview: bool = True  # a PNG per outfit
    reject_self_intersections: bool = True  # reject an outfit whose garment still folds through itself
    posing: str = "skin"  # 'skin': the paper's (skinned, corrected); 'drape': then draped in its pose (docs/outfits.md)
    drape_seconds: float = 2.5  # simulated seconds at most of each stage of the layered drape (the making pose's: twice)
    covering_check: bool = True  # reject an outfit whose field samples (sample_fields' settings) break the covering

    def check(self, where):
        _positive(where, count=self.count, max_iterations=self.max_iterations)
        _within(where, count=(self.count, 1, 1_000_000), max_iterations=(self.max_iterations, 1, 10_000),
                rings=(self.rings, 0, 100))
        self._check_poses(where)
        if self.posing not in ("drape", "skin"):
            raise ConfigError(f"{where}: key 'posing': {self.posing!r}: expected 'drape' or 'skin'")
        _within(where, drape_seconds=(self.drape_seconds, 0.1, 30.0))
        if not 0 < self.clearance <= 0.05:
            raise ConfigError(f"{where}: key 'clearance': {self.clearance} m: expected a few millimetres "
                              "(0 < clearance <= 0.05)")


    def _check_poses(self, where):
        """A count of the library's first poses, or known pose names (the library is data:
        ``lgnprep/body/poses.yaml``); the message names the flag or the key it came from."""
        from lgnprep.body.poses import pose_names  # the pose library's data, read when checked

        available = pose_names()
        origin = _origin(where, "poses", self.poses)
        known = f"the pose library has {len(available)} poses ({', '.join(available)})"
        if isinstance(self.poses, bool) or not isinstance(self.poses, (int, list)):
            raise ConfigError(f"{origin}: expected a count or a list of pose names; {known}")
        if isinstance(self.poses, int):
            if not 1 <= self.poses <= len(available):
                raise ConfigError(f"{origin}: {known}")
            return
        unknown = [p for p in self.poses if p not in available]
        if unknown or not self.poses or len(set(self.poses)) != len(self.poses):
            problem = (f"unknown pose(s) {', '.join(map(str, unknown))}" if unknown
                       else "no pose" if not self.poses else "a pose named twice")
            raise ConfigError(f"{origin}: {problem}; {known}")


@dataclass(frozen=True)
class SampleFieldsConfig(_Section):
    """``lgnprep sample-fields``: counts and scales of the samples (the paper's values)."""

    SECTION: typing.ClassVar[str] = "sample_fields"
    surface_count: int = 20480  # per layer, on the surface
    sigma: float = 0.05  # m, perturbation of surface and GIF level-set points
    uniform_ratio: int = 16  # near-surface : uniform
    gif_count: int = 20480  # per garment layer, on the GIF 0.5 level set
    boundary_count: int = 2048  # per garment layer, along its boundary edges
    boundary_sigma: float = 0.01  # m
    bounds_padding: float = 0.1  # m around the outfit's box for uniform samples
    remesh_resolution: int = 256  # watertight remesh grid
    gif_resolution: int = 96  # grid for the GIF level set
    gif_padding: float = 0.25  # m around a garment for its GIF level set (the GIF reaches 15-20 cm out)
    w_h: float = W_H
    delta: float = GIF_DELTA

    def check(self, where):
        _positive(where, surface_count=self.surface_count, uniform_ratio=self.uniform_ratio,
                  gif_count=self.gif_count, remesh_resolution=self.remesh_resolution,
                  gif_resolution=self.gif_resolution)
        _within(where, surface_count=(self.surface_count, 1, MAX_SAMPLES),
                uniform_ratio=(self.uniform_ratio, 1, 1000), gif_count=(self.gif_count, 1, MAX_SAMPLES),
                boundary_count=(self.boundary_count, 0, MAX_SAMPLES),
                sigma=(self.sigma, 1e-4, 1.0), boundary_sigma=(self.boundary_sigma, 1e-5, 1.0),
                bounds_padding=(self.bounds_padding, 0.0, 2.0), gif_padding=(self.gif_padding, 0.0, 2.0),
                remesh_resolution=(self.remesh_resolution, 8, MAX_GRID),
                gif_resolution=(self.gif_resolution, 8, MAX_GRID), delta=(self.delta, 0.0, 0.5))
        if not 0.5 < self.w_h < 1:
            raise ConfigError(f"{where}: key 'w_h': must lie in (0.5, 1), got {self.w_h}")


@dataclass(frozen=True)
class RenderViewsConfig(_Section):
    """``lgnprep render-views``: the training views."""

    SECTION: typing.ClassVar[str] = "render_views"
    views: int = 8
    size: int = 512
    margin: float = 0.05  # fraction of the half-extent left around the outfit
    colour_jitter: float = 0.15
    # RGB with pyrender's 4x multisampling (about 2.7x the RGB pass's cost in software GL); off,
    # the RGB takes one sample at each pixel centre, the rays its masks and labels come from
    antialias: bool = False

    def check(self, where):
        _positive(where, views=self.views, size=self.size)
        _within(where, views=(self.views, 1, 360), size=(self.size, 16, MAX_IMAGE),
                margin=(self.margin, 0.0, 1.0), colour_jitter=(self.colour_jitter, 0.0, 1.0))


@dataclass(frozen=True)
class ModelConfig(_Section):
    """The network's sizes (``lgnprep/net/model.py``); defaults: the authors' network
    (``alakhag/lgn``: ``apps/update.py``'s settings; docs/net.md)."""

    SECTION: typing.ClassVar[str] = "model"
    width: int = 256  # hourglass width (theirs 256; the stem is width/4, width/2)
    stacks: int = 4  # SDF encoder stacks (theirs num_stack 4)
    gif_stacks: int = 4  # GIF encoder stacks (theirs: the same HGFilter)
    hourglass_depth: int = 2  # levels per hourglass (theirs num_hourglass 2)
    feature_dim: int = 256  # encoder output channels (theirs hourglass_dim 256)
    norm_groups: int = 32  # GroupNorm groups (theirs 32)
    decoder_hidden: list[int] = field(default_factory=lambda: [512, 256, 128])  # theirs mlp_dim 257-512-256-128-1
    depth_scale: float = 51.2  # z feature = z * depth_scale (theirs DepthNormalizer: z * 256 / 5)
    generator_base: int = 64  # Pix2PixHD global generators: ngf 64
    generator_down: int = 4  # n_downsample_global 4
    generator_blocks: int = 9  # n_blocks_global 9
    init_std: float = 0.02  # encoders and generators: weights N(0, init_std) as theirs (0: PyTorch's defaults)
    feature_padding: str = "border"  # pixel-aligned features off the image: the border's (theirs clamps), or "zeros"

    def check(self, where):
        if self.feature_padding not in FEATURE_PADDINGS:
            raise ConfigError(f"{where}: key 'feature_padding': {safety.quote(self.feature_padding)} is not one of "
                              f"{', '.join(FEATURE_PADDINGS)}")
        # sizes as a checkpoint from elsewhere may set them: each bounds the model built from it
        # (a width of 10^5 asks for terabytes) at 8x the paper's
        _within(where, init_std=(self.init_std, 0.0, 1.0), width=(self.width, 4, 2048), stacks=(self.stacks, 1, 32),
                gif_stacks=(self.gif_stacks, 1, 32), hourglass_depth=(self.hourglass_depth, 1, 8),
                feature_dim=(self.feature_dim, 1, 2048), norm_groups=(self.norm_groups, 1, 2048),
                depth_scale=(self.depth_scale, 1e-3, 1e6), generator_base=(self.generator_base, 1, 512),
                generator_down=(self.generator_down, 0, 8), generator_blocks=(self.generator_blocks, 0, 72))
        if not 1 <= len(self.decoder_hidden) <= 16:
            raise ConfigError(f"{where}: key 'decoder_hidden': {len(self.decoder_hidden)} layers, outside the allowed "
                              "range [1, 16]")
        _within(where, **{f"decoder_hidden[{k}]": (size, 1, 4096) for k, size in enumerate(self.decoder_hidden)})


@dataclass(frozen=True)
class DataConfig(_Section):
    """What the training loader draws per item (``lgnprep/net/data.py``)."""

    SECTION: typing.ClassVar[str] = "data"
    sdf_points: int = 8000
    gif_points: int = 4000
    surface_points: int = 4000
    batch_size: int = 4
    workers: int = 4
    holdout_combinations: int = 0  # the last N garment combinations (every pose) are kept for evaluation
    holdout_views: list[int] = field(default_factory=list)  # views never trained on (default: none)
    # train on the views within this many degrees of the front (0 deg, the authors' camera): 45 takes
    # 0, 45 and 315 of the 8 rendered views; 180: all of them; 0: the front view alone
    azimuth_band: float = 45.0
    outfits: typing.Optional[list[str]] = None  # train on these outfit ids only

    def check(self, where):
        _positive(where, sdf_points=self.sdf_points, gif_points=self.gif_points,
                  surface_points=self.surface_points, batch_size=self.batch_size)
        _within(where, sdf_points=(self.sdf_points, 1, MAX_SAMPLES), gif_points=(self.gif_points, 1, MAX_SAMPLES),
                surface_points=(self.surface_points, 1, MAX_SAMPLES), batch_size=(self.batch_size, 1, 4096),
                workers=(self.workers, 0, 256), azimuth_band=(self.azimuth_band, 0.0, 180.0))
        if self.holdout_combinations < 0:
            raise ConfigError(f"{where}: key 'holdout_combinations': must be 0 or more")


@dataclass(frozen=True)
class PhaseConfig:
    name: str
    steps: int


@dataclass(frozen=True)
class TrainConfig(_Section):
    """The schedule and the losses (``lgnprep/net/train.py``, ``losses.py``); defaults: the
    authors' (Adam 1e-4; IGR weights of their ``IGRLoss``; the paper's covering loss)."""

    SECTION: typing.ClassVar[str] = "train"
    lr: float = 1e-4
    seed: int = 0
    checkpoint_every: int = 1000
    igr_weight: float = 1.0  # the IGR term beside L1 (theirs: its own optimiser step, weight 1)
    igr_surface: float = 1.0  # |s| on the surface (theirs lamda_ls 1)
    igr_normal: float = 1.0  # ||grad s - n|| on the surface (theirs lamda_nml 1)
    igr_eikonal: float = 1.0  # (||grad s|| - 1)^2 per layer (theirs lamda_reg 1)
    igr_zero: float = 0.1  # exp(-100 |s|) off the surface (theirs lamda_nz 0.1)
    cov_weight: float = 1.0  # L_cov beside L_sdf in the cov phase (the paper's addition)
    cov_lambda: float = 0.2  # lambda of L_cov (the paper)
    gif_loss: str = "bce"  # "bce" (the authors' code) or "l1" (SPEC.md's |h - h^|)
    # authors (the paper preset): an Adam per layer holding the shared encoder, L1 then IGR (then
    # GIF) steps per item and layer, as their sdf_trainer.py; joint: one Adam, one summed step per
    # batch, about 3x cheaper per step (the tiny preset's and the demo's; docs/net.md)
    optimiser: str = "authors"
    device: typing.Optional[str] = None  # cpu or cuda (default: cuda when available)
    # PIFuHD's pretrained normal networks (their pifuhd.pt, CC BY-NC 4.0; lgnprep/net/weights.py):
    # loaded and frozen, as the authors start; None: trained from scratch in the masks phase
    normal_weights: typing.Optional[str] = None
    # the field phases' inputs from the frozen generators (masks, normals), computed once per item
    # and kept up to this many MiB (0: computed again every step, as before; docs/net.md)
    frozen_inputs_mb: int = 1024
    phases: list[PhaseConfig] = field(default_factory=lambda: [
        PhaseConfig("masks", 20000), PhaseConfig("fields", 100000), PhaseConfig("cov", 20000)])

    def check(self, where):
        _positive(where, lr=self.lr, checkpoint_every=self.checkpoint_every)
        _within(where, frozen_inputs_mb=(self.frozen_inputs_mb, 0, 1 << 20))
        if self.gif_loss not in ("bce", "l1"):
            raise ConfigError(f"{where}: key 'gif_loss': {self.gif_loss!r} (expected bce or l1)")
        if self.optimiser not in OPTIMISERS:
            raise ConfigError(f"{where}: key 'optimiser': {self.optimiser!r} (expected {' or '.join(OPTIMISERS)})")
        names = ("masks", "fields", "cov")
        for k, phase in enumerate(self.phases):
            if phase.name not in names:
                raise ConfigError(f"{where}: key 'phases'[{k}]: name {phase.name!r} (expected one of "
                                  f"{', '.join(names)})")


@dataclass(frozen=True)
class InferConfig(_Section):
    """``lgn infer``: the grid and the covering post-processing."""

    SECTION: typing.ClassVar[str] = "infer"
    resolution: int = 256  # grid over the camera's box (theirs 256^3)
    epsilon: float = 1e-3  # s_j = s_i - epsilon where both GIFs are 1 (the paper 1e-3; their code 5e-3)

    def check(self, where):
        _within(where, resolution=(self.resolution, 8, MAX_GRID), epsilon=(self.epsilon, 0.0, 0.1))


SECTIONS = (GarmentsConfig, CombineConfig, SampleFieldsConfig, RenderViewsConfig, ModelConfig, DataConfig,
            TrainConfig, InferConfig)
NET_SECTIONS = ("model", "data", "train", "infer")


def machine_cores():
    """The cores this process may use (its CPU affinity), at least 1 and at most 1024: the
    default of ``workers``."""
    try:
        count = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        count = os.cpu_count() or 1
    return max(1, min(count, 1024))


@dataclass(frozen=True)
class Config:
    """A whole config file: the top-level keys and every section."""

    seed: int = 0
    workers: int = field(default_factory=machine_cores)  # items at a time, one process each
    threads: int = 0  # per worker; 0: the cores shared out (one each when workers = cores)
    garments: GarmentsConfig = field(default_factory=GarmentsConfig)
    combine: CombineConfig = field(default_factory=CombineConfig)
    sample_fields: SampleFieldsConfig = field(default_factory=SampleFieldsConfig)
    render_views: RenderViewsConfig = field(default_factory=RenderViewsConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    data: DataConfig = field(default_factory=DataConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    infer: InferConfig = field(default_factory=InferConfig)
    source: str = field(default="defaults", compare=False)

    @classmethod
    def from_dict(cls, data, source="config"):
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: expected a mapping of sections, got {type(data).__name__}")
        known = [f.name for f in fields(cls) if f.name != "source"]
        unknown = [k for k in data if k not in known]
        if unknown:
            raise ConfigError(f"{source}: unknown sections {', '.join(map(str, unknown))} "
                              f"(known: {', '.join(known)})")
        values = {}
        for section in SECTIONS:
            if section.SECTION in data:
                values[section.SECTION] = section.from_dict(data[section.SECTION],
                                                             f"{source}: section {section.SECTION!r}")
        for key in ("seed", "workers", "threads"):
            if key in data:
                values[key] = _coerce(data[key], int, f"{source}: key {key!r}")
        _within(source, workers=(values.get("workers"), 1, 1024), threads=(values.get("threads"), 0, 1024),
                seed=(values.get("seed"), 0, 2**63 - 1))
        return cls(**values, source=str(source))

    def as_dict(self):
        return {k: v for k, v in asdict(self).items() if k != "source"}

    def net_dict(self):
        """The network's sections, as a plain mapping (saved beside a run and in checkpoints)."""
        data = self.as_dict()
        return {k: data[k] for k in NET_SECTIONS}

    def replace(self, **sections):
        return dataclasses.replace(self, **sections)


def read_yaml(path):
    """A YAML file as a mapping; one-line errors for a missing or invalid file."""
    path = Path(path)
    try:
        data = safety.read_yaml(path, "config file")
    except LgnprepError as error:
        raise ConfigError(str(error)) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    return data


def load_config(path):
    """The :class:`Config` of a file, every section checked."""
    return Config.from_dict(read_yaml(path), str(path))


def dataset_config(path=None, folder="."):
    """The config a command uses: ``path`` if given, else ``FOLDER/lgnprep.yaml`` if present,
    else the defaults."""
    if path is not None:
        return load_config(path)
    candidate = Path(folder) / DATASET_CONFIG
    return load_config(candidate) if candidate.exists() else Config()


def preset_path(name):
    """Path of a packaged network preset (``tiny`` or ``paper``)."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    return Path(str(resources.files("lgnprep.presets").joinpath(f"{name}.yaml")))


def override(section, **values):
    """A section with the given keys replaced, skipping ``None`` (flags not given); checked."""
    given = {k: v for k, v in values.items() if v is not None}
    if not given:
        return section
    return type(section).from_dict({**section.as_dict(), **given}, f"flags of {section.SECTION}")


def merged(base, overlay, sections):
    """``base`` with the named sections taken from ``overlay`` where the overlay's file sets
    them (key by key)."""
    raw = read_yaml(overlay.source) if overlay.source not in ("defaults",) else {}
    replaced = {}
    for name in sections:
        if name in raw:
            current = getattr(base, name).as_dict()
            replaced[name] = type(getattr(base, name)).from_dict({**current, **(raw[name] or {})},
                                                                 f"{overlay.source}: section {name!r}")
    return base.replace(**replaced)
