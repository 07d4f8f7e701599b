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


def test_first_hit_distances_on_a_tube_within_each_segment():
    """:func:`lgnprep.geometry.contact.first_hit_distances`: from the axis of an open tube of
    radius 15 cm (240 sides), horizontal rays meet it at its radius (within the polygon's sag);
    a segment that stops short of it, or a ray above the tube, meets nothing (inf)."""
    from lgnprep.geometry.contact import first_hit_distances
    from tests.garments.test_fit import _tube

    vertices, faces = _tube(radius=0.15, height=0.5, around=240, up=4)
    angle = np.linspace(0.0, 2.0 * np.pi, 17)[:-1]
    directions = np.c_[np.cos(angle), np.zeros(16), np.sin(angle)]
    origins = np.tile([0.0, 0.2, 0.0], (16, 1))
    hit = first_hit_distances(vertices, faces, origins, directions, np.full(16, 0.5))
    assert np.allclose(hit, 0.15, atol=0.15 * (1 - np.cos(np.pi / 240)) + 1e-9)
    assert np.isinf(first_hit_distances(vertices, faces, origins, directions, np.full(16, 0.1))).all()
    assert np.isinf(first_hit_distances(vertices, faces, origins + [0.0, 0.4, 0.0], directions, np.full(16, 0.5))).all()
