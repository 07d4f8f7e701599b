"""Packaged network presets: ``tiny.yaml`` (minutes on 2 CPU cores) and ``paper.yaml`` (the
paper-sized network: the defaults of :mod:`lgnprep.config`); and ``pipeline_paper.yaml``, the
paper-sized pipeline (``pipelines/paper.yaml`` links to it) whose cost report.html projects."""
