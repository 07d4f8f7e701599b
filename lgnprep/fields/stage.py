"""``lgnprep sample-fields``: outfits -> HDF5 field shards (the shard runner of
:mod:`lgnprep.run.stage`: resumable, on any executor). This module declares the stage."""

from lgnprep.fields.sample import DATASETS, SampleFieldsConfig, sample_outfit
from lgnprep.outfits.folder import list_outfits
from lgnprep.run.stage import RunnerOptions, ShardStage, run_stage

FIELDS = ShardStage(name="fields", config_class=SampleFieldsConfig, work=sample_outfit, datasets=DATASETS)


def sample_fields(outfits, out, seed=0, config=None, workers=1, scheduler=None, local_cluster=False,
                  shard=None, outfits_per_shard=16, threads=0, log=print):
    """Sample every outfit folder under ``outfits`` into field shards under ``out``; returns the
    task reports (:func:`lgnprep.run.stage.run_stage`). ``config``: a mapping or a
    :class:`~lgnprep.config.SampleFieldsConfig`."""
    if not isinstance(config, SampleFieldsConfig):
        config = SampleFieldsConfig.from_dict(config or {})
    runner = RunnerOptions(workers, scheduler, local_cluster, shard, outfits_per_shard, threads)
    return run_stage(FIELDS, list_outfits(outfits), out, seed, config.as_dict(), runner, source=outfits, log=log)
