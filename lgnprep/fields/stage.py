"""``lgnprep sample-fields``: outfits -> HDF5 field shards (the shard runner of
:mod:`lgnprep.run.stage`: resumable, on any executor). This module declares the stage."""

from lgnprep.fields.sample import DATASETS, SampleFieldsConfig, sample_outfit
from lgnprep.outfits.folder import list_outfits
from lgnprep.run.stage import RunnerOptions, ShardStage, run_stage, section

FIELDS = ShardStage(name="fields", config_class=SampleFieldsConfig, work=sample_outfit, datasets=DATASETS)


def sample_fields(outfits, out, config=None, runner=None, seed=0, log=print):
    """Sample every outfit folder under ``outfits`` into field shards under ``out``; returns the
    task reports (:func:`lgnprep.run.stage.run_stage`). ``config``: the
    :class:`~lgnprep.config.SampleFieldsConfig` (a mapping is read into one; None: the
    defaults); ``runner``: the :class:`~lgnprep.run.stage.RunnerOptions` (None: serial)."""
    config = section(config, SampleFieldsConfig)  # first: a bad config is told before the outfits are read
    return run_stage(FIELDS, list_outfits(outfits), out, config,
                     runner or RunnerOptions(), seed, source=outfits, log=log)
