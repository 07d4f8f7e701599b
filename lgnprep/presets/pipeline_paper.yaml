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
  body_params: random   # an anny phenotype drawn per combination (recorded in outfit.json)
sample_fields:
  surface_count: 20480
  gif_count: 20480
  boundary_count: 2048
  remesh_resolution: 256
  gif_resolution: 96
render_views:
  views: 8
  size: 512
# The network (model, data, train, infer): the authors' network, losses and schedule, which are
# the defaults of lgnprep/config.py and the packaged preset `paper` (docs/net.md lists every
# knob beside the authors' value). Only what differs is stated here.
data:
  holdout_combinations: 100   # about 5% of the 1,715 combinations, in all their poses, for evaluation
infer:
  epsilon: 0.005              # the authors' apps/update.py (the paper: 1e-3)
