"""``lgnprep sample-fields``: outfits -> HDF5 field shards (the shard runner of
:mod:`lgnprep.run.stage`: resumable, on any executor). This module declares the stage."""

from lgnprep.fields.sample import DATASETS, SampleFieldsConfig, sample_outfit
from lgnprep.outfits.folder import list_outfits
from lgnprep.run.lock import out_lock
from lgnprep.run.stage import RunnerOptions, ShardStage, run_stage, section

FIELDS = ShardStage(name="fields", config_class=SampleFieldsConfig, work=sample_outfit, datasets=DATASETS)


def sample_fields(outfits, out, config=None, runner=None, seed=0, log=print):
    """Sample every outfit folder under ``outfits`` into field shards under ``out``; returns the
    task reports (:func:`lgnprep.run.stage.run_stage`). ``config``: the
    :class:`~lgnprep.config.SampleFieldsConfig` (a mapping is read into one; None: the
    defaults); ``runner``: the :class:`~lgnprep.run.stage.RunnerOptions` (None: serial). A second
    run into the same ``out`` at once is refused (:func:`lgnprep.run.lock.out_lock`)."""
    config = section(config, SampleFieldsConfig)  # first: a bad config is told before the outfits are read
    folders = list_outfits(outfits)
    with out_lock(out, "lgnprep sample-fields", log, name=FIELDS.name):
        return run_stage(FIELDS, folders, out, config, runner or RunnerOptions(), seed, source=outfits, log=log)
