schema_version: 1
description: 'Inputs lgnprep ships or installs; each run writes its own data_manifest.yaml beside its outputs (inputs
  and outputs with sha256). Check with: lgnprep manifest verify data_manifest.yaml'
inputs:
  body:
    model: anny
    version: '0.6.2 (pip: anny>=0.6)'
    topology: anny-full
    source: https://pypi.org/project/anny/ (NAVER Corporation), built on MakeHuman
    licence: 'Apache-2.0 (code); MakeHuman base mesh and rig CC0; anny notes that optional assets it may download
      are non-commercial: lgnprep uses none of them'
    phenotype_default:
      gender: 0.5
      age: 0.5
      muscle: 0.5
      weight: 0.5
      height: 0.5
      proportions: 0.5
  builtin_shapes:
    source: 'lgnprep/geometry/shapes.py (procedural: open tube, sphere, demo T-shirt)'
    licence: same as lgnprep
  garments:
    source: synthesized by lgnprep garments synth on the anny body (no external garment data in the demo), each
      cut from its own flat pattern and draped by the cloth engine below
    licence: CC0-1.0
  cloth_engine:
    name: newton SolverStyle3D
    version: '1.8.0 (pip: newton>=1.8,<1.9; on warp-lang)'
    source: https://pypi.org/project/newton/ (the Newton physics engine, Linux Foundation project)
    licence: Apache-2.0
  files:
  - path: lgnprep/outfits/rules.yaml
    sha256: c06276486aed3a1f3e1daa08793fa4e35db5b09de1884e787bfb7eb05e5c5f75
    licence: same as lgnprep
  - path: lgnprep/body/poses.yaml
    sha256: 291ac28405579d1df2b24cf8744e9a1920404e7068f6a3f5f489c1020290f247
    licence: same as lgnprep
  - path: pipelines/demo.yaml
    sha256: 09690d2f6704c26c9b0664a3b5f86fa9d7f06bdad036003b9d047d6313d8f8a4
    licence: same as lgnprep
  - path: lgnprep/presets/tiny.yaml
    sha256: ddaedefc10d524a3ef04a48d6dbbecd1f295be57e214297ae1ec954c83e69156
    licence: same as lgnprep
  - path: lgnprep/presets/pipeline_paper.yaml
    sha256: cee96ee43a2c915676634f550aa9bdf9b1e2d71cd36f2c2a2d4a9f510816395e
    licence: same as lgnprep
  - path: lgnprep/presets/paper.yaml
    sha256: 6fc9908f75234e59a795367fd94f4c49648ec97fe58bcb2a910d839f54fe955a
    licence: same as lgnprep
outputs: {}
