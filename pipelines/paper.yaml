# The paper-sized network (4 hourglass stacks, 512 px views): a GPU run.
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
