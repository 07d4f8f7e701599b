"""The vectorized target reader gives anny's own reader's tensors, bit for bit."""

import gzip
from pathlib import Path

import numpy as np
import pytest

from lgnprep.body.anny_targets import fast_targets, parse_target, read_target
from lgnprep.errors import LgnprepError

torch = pytest.importorskip("torch")
full_model = pytest.importorskip("anny.models.full_model")
roma = pytest.importorskip("roma")

VERTICES = 19158


def _world():
    # the transformation anny's load_data passes its reader (decimetres, Y up -> metres, Z up)
    rotation = roma.euler_to_rotmat("X", [90], degrees=True, dtype=torch.float64)
    return roma.Linear(0.1 * rotation)[None]


def _targets():
    root = Path(full_model.__file__).resolve().parents[1] / "data"
    return sorted(root.rglob("*.target.gz"))


def test_real_targets_read_as_anny_reads_them():
    files = _targets()
    assert len(files) > 1000
    world = _world()
    for path in files[:: len(files) // 12]:
        theirs = full_model.load_blend_shape(str(path), VERTICES, world, torch.float64)
        ours = read_target(str(path), VERTICES, world, torch.float64)
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape == (VERTICES, 3)
        assert torch.equal(ours, theirs), path.name
        assert torch.count_nonzero(ours) > 0


def test_odd_lines_read_as_anny_reads_them(tmp_path):
    # a vertex listed twice (the last line wins), short decimals, exponents, a missing newline
    text = b"7 .001 -.5 2\n3 1e-3 0 0\n7 -1.25 +3 .0\n0 0 0 4.5e1"
    path = tmp_path / "odd.target.gz"
    path.write_bytes(gzip.compress(text))
    world = _world()
    theirs = full_model.load_blend_shape(str(path), 10, world, torch.float64)
    ours = read_target(str(path), 10, world, torch.float64)
    assert torch.equal(ours, theirs)
    plain = parse_target(text, 10, "odd")
    assert plain[7].tolist() == [-1.25, 3.0, 0.0] and plain[0, 2] == 45.0
    assert np.count_nonzero(plain.any(axis=1)) == 3


@pytest.mark.parametrize(
    "text, words",
    [
        (b"1 0 0\n", "3 numbers a line"),
        (b"1 0 0 0\n2 0 0\n", "not a MakeHuman target"),
        (b"12 0 0 0\n", "vertex index 12 outside"),
        (b"-1 0 0 0\n", "vertex index -1 outside"),
        (b"1.5 0 0 0\n", "not an integer"),
        (b"1 nan 0 0\n", "not an integer"),
        (b"1 x 0 0\n", "not a MakeHuman target"),
    ],
)
def test_a_bad_target_names_its_file(text, words):
    with pytest.raises(LgnprepError, match=words) as error:
        parse_target(text, 10, "bad.target.gz")
    assert "bad.target.gz" in str(error.value)


def test_an_empty_target_is_zero():
    assert not parse_target(b"\n", 4, "empty").any()


def test_the_stand_in_is_put_back():
    original = full_model.load_blend_shape
    with fast_targets() as used:
        assert used and full_model.load_blend_shape is read_target
    assert full_model.load_blend_shape is original
    with pytest.raises(RuntimeError):
        with fast_targets():
            raise RuntimeError
    assert full_model.load_blend_shape is original


def test_an_anny_with_another_reader_keeps_its_own(monkeypatch):
    def other(path, count):
        return None

    monkeypatch.setattr(full_model, "load_blend_shape", other)
    with fast_targets() as used:
        assert not used and full_model.load_blend_shape is other
