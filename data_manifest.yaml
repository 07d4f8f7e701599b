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
    source: synthesized by lgnprep garments synth on the anny body (no external garment data in the demo)
    licence: CC0-1.0
  files:
  - path: lgnprep/outfits/rules.yaml
    sha256: e4fd24f9ee293019936bdeab214c12ff1453a6ef9e6e513533ff5f32cfee7665
    licence: same as lgnprep
  - path: lgnprep/body/poses.yaml
    sha256: 291ac28405579d1df2b24cf8744e9a1920404e7068f6a3f5f489c1020290f247
    licence: same as lgnprep
  - path: pipelines/demo.yaml
    sha256: 5fe3eae202148662f87f6182877e92fa8dd75db5e85c6dbffb1203615eb18cd1
    licence: same as lgnprep
  - path: lgnprep/presets/tiny.yaml
    sha256: e2329601eb2dda229710205f7d7eb130c35f7db974c0d86143f140f7be575dfb
    licence: same as lgnprep
  - path: pipelines/paper.yaml
    sha256: a5c41b58fb1bb177019912fd78f53ff7921438a1602d66493b3de9f76f3ca301
    licence: same as lgnprep
  - path: lgnprep/presets/paper.yaml
    sha256: 0f5d45ba515fef8f85b5cd6517ff07d9b4bec605f6efbbec6f03fd436995047d
    licence: same as lgnprep
outputs: {}
