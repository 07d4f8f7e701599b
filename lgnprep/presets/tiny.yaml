# The tiny network: a few minutes on 2 CPU cores (tests, the demo; `lgn train SHARDS` on a CPU). Sizes are the model's knobs;
# the phases are SPEC.md's schedule: mask generators, then SDF + GIF subsystems, then the covering loss.
model:
  width: 16
  stacks: 1
  hourglass_depth: 2
  gif_stacks: 1
  unet_base: 8
  unet_depth: 2
  decoder_hidden: [64, 64]
data:
  sdf_points: 1024
  gif_points: 512
  surface_points: 512
  batch_size: 2
  workers: 0
train:
  lr: 0.001
  seed: 0
  checkpoint_every: 50
  igr_weight: 0.1
  cov_weight: 1.0
  phases:
    - {name: masks, steps: 300}
    - {name: fields, steps: 300}
    - {name: cov, steps: 60}
infer:
  resolution: 64
  epsilon: 0.001
