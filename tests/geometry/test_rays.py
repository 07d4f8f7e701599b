import numpy as np
import pytest
import trimesh

from lgnprep.geometry.rays import segment_hits
from lgnprep.geometry.shapes import demo_tshirt, open_tube


@pytest.mark.parametrize("multiple_hits", [True, False], ids=["all hits", "first hit"])
@pytest.mark.parametrize("mesh", [open_tube(sections=40, rings=8), demo_tshirt(spacing=0.03)], ids=["tube", "tshirt"])
def test_segment_hits_are_trimeshs_hits_within_the_segment(mesh, multiple_hits):
    vertices, faces = mesh
    engine = trimesh.Trimesh(vertices, faces, process=False).ray
    rng = np.random.default_rng(5)
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    origins = rng.uniform(low, high, (4000, 3))
    directions = rng.normal(size=(4000, 3))
    lengths = rng.uniform(0.0, 0.5, 4000) * (high - low).max()
    got = segment_hits(engine, origins, directions, lengths, multiple_hits=multiple_hits)
    expected = engine.intersects_id(origins, directions, multiple_hits=multiple_hits, return_locations=True)
    unit = directions / np.linalg.norm(directions, axis=1, keepdims=True)

    def within(face, ray, location):
        t = np.einsum("ij,ij->i", location - origins[ray], unit[ray])
        keep = t <= lengths[ray]
        return np.asarray(face)[keep], np.asarray(ray)[keep], np.asarray(location)[keep]

    got, expected = within(*got), within(*expected)
    assert len(expected[0]) > 300  # segments that do reach the cloth
    for a, b in zip(got, expected):
        assert np.array_equal(a, b)
