# The paper-sized run (lgnprep run pipelines/paper.yaml --out DIR): every category and variant,
# 7 poses, 8 views at 512 px, the paper's sample counts (the SampleConfig defaults), and the
# paper-sized network (4 hourglass stacks) for a GPU. About 12,000 outfits as in the paper:
# 1,715 combinations x 7 poses; plan on days of CPU for the data (see the benchmarks).
seed: 0
workers: 16
garments:
  count: 10          # 10 garments of each of the 12 variants
  spacing: 0.01
combine:
  poses: 7
  count: 1715
  clearance: 0.003
sample_fields:
  surface_count: 20480
  gif_count: 20480
  boundary_count: 2048
  remesh_resolution: 256
  gif_resolution: 96
render_views:
  views: 8
  size: 512
model:
  width: 256
  stacks: 4
  hourglass_depth: 4
  gif_stacks: 2
  unet_base: 64
  unet_depth: 5
  decoder_hidden: [1024, 512, 256, 128]
data:
  sdf_points: 8000
  gif_points: 4000
  surface_points: 4000
  batch_size: 4
  workers: 4
  holdout_views: [0]
train:
  lr: 0.0001
  seed: 0
  checkpoint_every: 1000
  igr_weight: 0.1
  cov_weight: 1.0
  phases:
    - {name: masks, steps: 20000}
    - {name: fields, steps: 100000}
    - {name: cov, steps: 20000}
infer:
  resolution: 256
  epsilon: 0.001
