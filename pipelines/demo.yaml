# The README demo: the whole chain on 2 CPU cores in minutes (lgnprep run pipelines/demo.yaml).
# From a fresh clone (2026-12-21 22:31, c356818: garments from pattern programs, outfits draped
# as cloth; 2-core machine, 24.1 s for the first 100 masks steps): install 60 s, garments 229 s
# (0 draws rejected), combine 349 s (18 of 24 written, the guard at most 1.2 cm), fields 23 s,
# views 30 s, training 170 s, infer, eval and report 23 s: 14.8 min. Held-out (body, shirt, pant),
# seed 0: Chamfer 4.48 / 4.34 / 7.88 cm. The runs below are the shell's garments, skinned.
# From a fresh clone (2026-12-21 03:47, 2-core machine, 0.30 s per masks step): install 94 s,
# garments 277 s (the body model's first build 58 s beside the cloth kernels' compile; 2 draws
# rejected), combine 50 s (19 of 24 written), fields 33 s, views 36 s, training 262 s (910 steps),
# infer, eval and report 42 s: 13.5 min (README; docs/pipeline.md has its lines with their times;
# again at 04:28: 15.2 min at 0.38 s a masks step; about 16.5-17 min at the 0.45 s of the run
# before). Held-out combination (body, pant,
# shirt, coat), seed 0: Chamfer 4.62 / 7.84 / 5.73 / 6.33 cm. The version before: 20.9 min
# (01:28, 0.45 s a masks step), the same Chamfer; 2026-12-20,
# twice: 27.8 / 29.7 min; (body, shirt, skirt) 4.93 / 3.27 / 3.48 and 4.70 / 5.59 / 4.40 cm
# at 1,350 steps; an earlier library, over seeds 0-2: body 3.93 cm.
# Earlier versions (6 combinations, IGR's exp term, 64^3): 16 min 6 s, (body, dress) 5.3 / 5.4 cm;
# offset shells, 4 min 50 s, (body, dress, coat) 4.4 / 2.4 / 2.6 cm (training seed 1: 6.7 / 5.1 / 3.6 cm).
# Views of 128 px: at 96 px (5 min 26 s) that run gave 6.2 / 3.6 / 3.4 cm, at 160 px (8 min 40 s)
# 4.9 / 3.4 / 3.0 cm; 1,500 fields steps instead of 900 at 128 px gave 6.1 / 3.8 / 3.8 cm (the five
# trained combinations were overfitted), docs/speed.md.
# Each section is what the stage command reads with --config.
seed: 0
workers: 2
garments:
  count: 1
  spacing: 0.015
  edge: 0.03       # cloth of 3 cm triangles: the 12 drapes take a few minutes on 2 cores
  drape_seconds: 2.5   # every demo garment that settles does so by 2.25 s: a draw still moving is given up sooner
combine:
  poses: [rest, t_pose]
  count: 12       # 12 combinations drawn (some rejected), the last held out: 6 trained on over-fitted (docs/speed.md)
  clearance: 0.003
  body_params: random   # an anny phenotype drawn per combination (recorded in outfit.json)
  # each outfit draped as cloth on its body, in its pose, inside out (docs/outfits.md); the
  # command's own default is the paper's skin path. On designed garments (2026-12-21): 19 of 24
  # written, the guard moving the cloth at most 1.2 cm, 254 s wall on 2 workers
  posing: drape
sample_fields:
  surface_count: 4096
  gif_count: 4096
  boundary_count: 512
  remesh_resolution: 128
  gif_resolution: 48
render_views:
  views: 8
  size: 128   # 112 px on the same outfits (seed 0): 4.46 / 7.77 / 5.61 / 6.02 cm against 4.62 / 7.84 / 5.73 / 6.33, training 295 s; one seed, not adopted yet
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
  azimuth_band: 180         # all 8 views (the paper preset: the near-front 0, 45 and 315)
train:
  lr: 0.001
  optimiser: joint   # one summed Adam step per batch: the authors' per-layer steps cost ~3x per step (docs/net.md)
  seed: 0
  checkpoint_every: 100
  igr_weight: 1.0   # the authors' weight: held-out Chamfer better in 10 of 12 paired measures against 0.1, 2 seeds (docs/speed.md)
  # no exp(-100 |s|) term at the SDF samples (theirs 0.1): near a thin arm every sample is within
  # 3 cm of the surface, and the term pushed the tiny network's arms away (docs/speed.md)
  igr_zero: 0.0
  # 910 steps (was 1,350) for the 15-minute bound of issue 41: on the same shards (2026-12-20's
  # fresh-clone run), (body, shirt, skirt) Chamfer 4.83 / 4.47 / 3.65 cm (seed 0) and
  # 4.45 / 3.76 / 2.73 cm (seed 1), against 4.93 / 3.27 / 3.48 cm at 1,350 (seed 0): within what
  # two fresh clones gave at 1,350 (shirt 3.27-5.59 cm); 403 s at 0.44 s a step here
  # 750 steps (200 / 480 / 70) on the shards of 2026-12-21's fresh clone: body / pant / shirt / coat
  # 4.56 / 21.85 / 5.51 / 10.55 cm against 4.62 / 7.84 / 5.73 / 6.33 at 910 (seed 0): 910 stays
  phases:
    - {name: masks, steps: 300}
    - {name: fields, steps: 540}
    - {name: cov, steps: 70}
infer:
  resolution: 128   # 1.6 cm cells: the arms are a few cm across (64^3: body 4.15 cm mean over 3 seeds, 128^3: 3.93)
  epsilon: 0.001
