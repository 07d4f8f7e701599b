# The tiny network: the structure of the paper's (docs/net.md) at small widths, a few minutes on
# 2 CPU cores (tests, the demo; `lgn train SHARDS` on a CPU). The phases are SPEC.md's schedule:
# mask generators and normal networks, then the SDF and GIF subsystems on their predictions,
# then the covering loss.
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
  azimuth_band: 180   # all 8 views: a few minutes of CPU training needs every view it can get (the paper preset: 45)
train:
  lr: 0.001
  optimiser: joint   # one summed Adam step per batch: the authors' per-layer steps cost ~3x per step (docs/net.md)
  seed: 0
  checkpoint_every: 50
  igr_weight: 0.1   # the authors' 1.0 beside L1 slows a few-hundred-step CPU run down (docs/net.md)
  phases:
    - {name: masks, steps: 300}
    - {name: fields, steps: 300}
    - {name: cov, steps: 60}
infer:
  resolution: 64
  epsilon: 0.001
