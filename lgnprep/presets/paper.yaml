# The paper-sized network: the defaults of lgnprep/config.py (ModelConfig, DataConfig,
# TrainConfig, InferConfig), stated here so `lgn train --config paper` and the CUDA default of
# `lgn train SHARDS` name them. See docs/net.md for every knob.
model: {}
data: {}
train: {}
infer: {}
