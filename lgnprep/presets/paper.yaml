# The paper-sized network: the authors' architecture, losses and schedule, which are the
# defaults of lgnprep/config.py (ModelConfig, DataConfig, TrainConfig), so that
# `lgn train --config paper` and the CUDA default of `lgn train SHARDS` name them. Only what
# differs from the defaults is stated: their inference epsilon (apps/update.py: 5e-3; the paper
# and the default: 1e-3). docs/net.md lists every knob beside the authors' value.
model: {}
data: {}
train: {}
infer:
  epsilon: 0.005
