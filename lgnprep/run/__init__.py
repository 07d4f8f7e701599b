"""Planning and execution of stages: serial, a local process pool, or a Dask cluster."""
