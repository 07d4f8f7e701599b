# The README demo: the whole chain on 2 CPU cores in minutes (lgnprep run pipelines/demo.yaml).
# Each section is what the stage command reads with --config.
seed: 0
workers: 2
garments:
  count: 1
  spacing: 0.015
combine:
  poses: [rest, t_pose]
  count: 3
  clearance: 0.003
  body_params: random   # an anny phenotype drawn per combination (recorded in outfit.json)
sample_fields:
  surface_count: 4096
  gif_count: 4096
  boundary_count: 512
  remesh_resolution: 128
  gif_resolution: 48
render_views:
  views: 8
  size: 96
model:
  width: 16
  stacks: 1
  gif_stacks: 1
  hourglass_depth: 1
  feature_dim: 16
  norm_groups: 8
  decoder_hidden: [32, 16, 8]
  generator_base: 8
  generator_down: 2
  generator_blocks: 1
data:
  sdf_points: 1024
  gif_points: 512
  surface_points: 512
  batch_size: 2
  workers: 0
  holdout_combinations: 1   # the last combination (both poses) is never trained on: infer runs on it
train:
  lr: 0.001
  seed: 0
  checkpoint_every: 100
  igr_weight: 0.1
  phases:
    - {name: masks, steps: 200}
    - {name: fields, steps: 200}
    - {name: cov, steps: 40}
infer:
  resolution: 64
  epsilon: 0.001
