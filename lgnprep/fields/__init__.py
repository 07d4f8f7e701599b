"""The sample-fields stage: ground-truth SDF and GIF samples into HDF5 shards."""
