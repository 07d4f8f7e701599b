"""The names of a dataset's and a run's folders and files, in one place: the stages write them,
``lgnprep run`` chains them and ``report.html`` reads them, so a rename here reaches every
reader (a literal elsewhere would turn into a silent "missing" in the report).

A run (``lgnprep run CONFIG --out OUT``), each stage in its folder::

    OUT/garments/   the garment library (GARMENTS_DIR): garments_config.yaml, library.png
    OUT/outfits/    combined outfits (OUTFITS_DIR): combine_config.yaml, COMBINE_SUMMARY,
                    COMBINE_SECONDS, rejected/, per outfit COMBINE_RECORD
    OUT/shards/     field and view shards (SHARDS_DIR): fields_config.json, views_config.json,
                    FIELDS_CHECKS
    OUT/run/        training (RUN_DIR): train_config.yaml, METRICS, LOSS_PICTURE, checkpoints/
    OUT/pred/       the held-out prediction (PRED_DIR): EVAL
    OUT/            pipeline_config.yaml, PROJECTION, STAGE_SECONDS, MANIFEST, REPORT

Every stage writes the config it resolved as ``<stage>_config.<yaml|json>``
(:func:`resolved_config`).
"""

#: Folders of a dataset (the commands' defaults) and of a run.
GARMENTS_DIR, OUTFITS_DIR, SHARDS_DIR, RUNS_DIR = "garments", "outfits", "shards", "runs"
RUN_DIR, PRED_DIR = "run", "pred"
#: Combine: the summary table, seconds of work per outfit, each outfit's record (its resume
#: marker), the folder of rejected outfits.
COMBINE_SUMMARY = "combine_summary.json"
COMBINE_SECONDS = "combine_seconds.json"
COMBINE_RECORD = "combine_record.json"
REJECTED_DIR = "rejected"
#: Fields: the ground-truth checks of every shard (written by ``lgnprep run``).
FIELDS_CHECKS = "fields_checks.json"
#: Training and evaluation.
METRICS = "metrics.csv"
LOSS_PICTURE = "loss.png"
EVAL = "eval.json"
#: A prediction folder's record of its input (``lgn infer``; ``lgn eval`` compares it).
PREDICTION = "prediction.json"
#: The run's own files.
PROJECTION = "projection.json"
STAGE_SECONDS = "stage_seconds.json"
MANIFEST = "data_manifest.yaml"
REPORT = "report.html"
EXPORT_SUMMARY = "export_summary.json"


def resolved_config(stage, suffix="yaml"):
    """``combine`` -> ``combine_config.yaml``: the file a stage writes its resolved config to."""
    return f"{stage}_config.{suffix}"
