"""Packaged network presets: ``tiny.yaml`` (minutes on 2 CPU cores) and ``paper.yaml`` (the
paper-sized network: the defaults of :mod:`lgnprep.config`)."""
