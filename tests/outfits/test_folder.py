"""Reading an outfit folder: bad files are named with what is wrong."""

import numpy as np
import pytest

from lgnprep.errors import LgnprepError
from lgnprep.geometry.shapes import open_tube, sphere
from lgnprep.outfits.folder import load_outfit
from tests.reference import write_outfit


@pytest.fixture
def outfit(tmp_path):
    return write_outfit(tmp_path, "o0000_rest", [("body", *sphere(0.3, 2)), ("shirt", *open_tube(0.4, 0.5, 16, 4))])


def test_an_outfit_reads_back(outfit):
    _, layers = load_outfit(outfit)
    assert [l.category for l in layers] == ["body", "shirt"]
    assert np.isfinite(layers[1].vertices).all() and layers[1].faces.dtype == np.int64


def test_a_truncated_mesh_is_named(outfit):
    path = sorted(outfit.glob("layer_01_*.ply"))[0]
    path.write_bytes(path.read_bytes()[:300])
    with pytest.raises(LgnprepError, match=rf"{path.name}: cannot be read as a mesh .*truncated"):
        load_outfit(outfit)


def test_a_missing_mesh_is_named(outfit):
    path = sorted(outfit.glob("layer_01_*.ply"))[0]
    path.unlink()
    with pytest.raises(LgnprepError, match=rf"{path.name}: missing \(listed in .*outfit.json\)"):
        load_outfit(outfit)
