"""``lgnprep combine`` on a small synthesized library (needs anny)."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from lgnprep.errors import LgnprepError
from lgnprep.categories import SLEEVE_ORDER
from lgnprep.garments.library import load_garment, save_garment
from lgnprep.io.checksum import sha256_file
from lgnprep.geometry.triangles import self_intersecting_faces

RULES = """
sleeve_rule: inner_not_shorter
combinations:
  - name: shirt_pant_coat
    layers: [shirt, pant, coat]
"""


@pytest.fixture(scope="module")
def library(tmp_path_factory, anny_available):
    from lgnprep.garments.build import synth_library

    root = tmp_path_factory.mktemp("library")
    synth_library(root, seed=3, count=1, spacing=0.02, log=lambda message: None, cloth=False)
    return root


@pytest.fixture(scope="module")
def rules(tmp_path_factory):
    path = tmp_path_factory.mktemp("rules") / "rules.yaml"
    path.write_text(RULES)
    return path


@pytest.fixture(scope="module")
def combined(library, rules, tmp_path_factory):
    from lgnprep.outfits.combine import combine

    out = tmp_path_factory.mktemp("outfits")
    records = combine(library, out, poses=["rest", "walk"], count=1, seed=5, rules_path=rules,
                      log=lambda message: None)
    return out, records


def _files(folder):
    """Every file's bytes, but the log of seconds (timings differ between runs)."""
    return {p.relative_to(folder): p.read_bytes() for p in sorted(Path(folder).rglob("*"))
            if p.is_file() and p.name != "combine_seconds.json"}


def _inter_layer_faces(a, b):
    """Faces of two meshes that intersect each other: pymeshlab (vcglib), independent of ours."""

    merged_v = np.concatenate([a.vertices, b.vertices])
    merged_f = np.concatenate([a.faces, b.faces + len(a.vertices)])
    return (self_intersecting_faces(merged_v, merged_f)
            - self_intersecting_faces(a.vertices, a.faces) - self_intersecting_faces(b.vertices, b.faces))


def test_outfits_are_written_with_their_metadata(combined, library):
    out, records = combined
    assert [r["id"] for r in records] == ["o0000_rest", "o0000_walk"]
    written = [r for r in records if r["status"] == "ok"]
    assert written, [r["reason"] for r in records]
    for record in written:
        meta = json.loads((out / record["id"] / "outfit.json").read_text())
        assert [layer["category"] for layer in meta["layers"]] == ["body", "shirt", "pant", "coat"]
        assert meta["covers"] == [[1, 0], [2, 0], [2, 1], [3, 0], [3, 1], [3, 2]]
        assert meta["pose"] == record["id"].split("_", 1)[1]
        assert meta["seed"] == 5 and meta["clearance_m"] == 0.003
        assert set(meta["body"]["phenotype"]) >= {"gender", "age", "weight"}
        sleeves = []
        for layer in meta["layers"]:
            assert (out / record["id"] / layer["mesh"]).exists()
            if layer["index"]:
                source = load_garment(Path(layer["library_path"]))
                assert layer["sha256"] == sha256_file(source.path / "mesh.ply") == source.meta["sha256"]
                if source.meta.get("sleeve"):
                    sleeves.append(SLEEVE_ORDER[source.meta["sleeve"]])
        assert sleeves == sorted(sleeves, reverse=True)  # inner sleeves never shorter
        assert all(p["value"] < 1e-4 for p in meta["penetration_m"])
        assert (out / record["id"] / "preview.png").stat().st_size > 1000
    summary = json.loads((out / "combine_summary.json").read_text())
    assert summary["written"] + summary["rejected"] == 2


def test_written_outfits_do_not_intersect_by_an_independent_test(combined):
    """vcglib's triangle-triangle test finds no face of one layer crossing another."""
    out, records = combined
    for record in records:
        if record["status"] != "ok":
            continue
        meta = json.loads((out / record["id"] / "outfit.json").read_text())
        meshes = [trimesh.load(out / record["id"] / layer["mesh"], process=False) for layer in meta["layers"]]
        for outer, inner in meta["covers"]:
            assert _inter_layer_faces(meshes[outer], meshes[inner]) == 0, (record["id"], outer, inner)
        # the record's self-intersection counts (the untangling's last test) hold for the written meshes
        for k, mesh in enumerate(meshes[1:], start=1):
            assert record["correction"][k]["self_intersecting_faces"] == self_intersecting_faces(
                mesh.vertices, mesh.faces), (record["id"], k)


def test_before_penetration_is_measured_and_removed(combined):
    _, records = combined
    pairs = [p for r in records for p in r["pairs"]]
    assert any(p["before"]["crossings"] > 0 for p in pairs)  # skinning alone leaves intersections
    for record in records:
        if record["status"] == "ok":
            assert all(p["after"]["crossings"] == 0 for p in record["pairs"])


def test_same_seed_same_bytes_and_workers_agree(combined, library, rules, tmp_path):
    from lgnprep.outfits.combine import combine

    out, _ = combined
    again = tmp_path / "again"
    combine(library, again, poses=["rest", "walk"], count=1, seed=5, rules_path=rules, workers=2,
            log=lambda message: None)
    assert _files(again) == _files(out)


def test_the_body_model_load_is_timed_apart_from_the_outfit(library, rules, tmp_path, monkeypatch):
    """A process's first outfit loads the body model: those seconds are its ``setup_seconds``,
    not the outfit's (which the projections scale by the outfit count)."""
    import time

    from lgnprep.outfits import combine as module
    from lgnprep.outfits.plan import plan_specs

    loads = []

    def slow_load():
        loads.append(1)
        time.sleep(0.5)

    monkeypatch.setattr(module, "_POSING", None)
    monkeypatch.setattr(module, "load_body_model", slow_load)
    specs = plan_specs(library, ["rest", "walk"], 1, 5, rules_path=rules, log=lambda message: None)
    first, second = (module.run_spec(spec, tmp_path) for spec in specs)
    assert loads == [1]  # once per process
    assert first["setup_seconds"] >= 0.5 and second["setup_seconds"] == 0.0
    assert first["seconds"] > 0 and second["seconds"] > 0


def test_resume_skips_finished_outfits(combined, library, rules, tmp_path):
    import shutil

    from lgnprep.outfits.combine import combine

    out, records = combined
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    redo = records[0]["id"]
    target = copy / redo if records[0]["status"] == "ok" else copy / "rejected" / f"{redo}.json"
    shutil.rmtree(target) if target.is_dir() else target.unlink()
    lines = []
    combine(library, copy, poses=["rest", "walk"], count=1, seed=5, rules_path=rules, log=lines.append)
    assert any("1 outfits already finished" in line for line in lines)
    assert sum("[1/1]" in line for line in lines) == 1
    assert _files(copy) == _files(out)
    from lgnprep.outfits.combine import read_seconds

    seconds = read_seconds(copy)  # the first run's timings kept, the redone outfit's renewed
    assert set(seconds) == {r["id"] for r in records} and min(seconds.values()) > 0
    assert seconds[redo] != read_seconds(out)[redo]


def test_each_pose_is_counted_when_it_is_written_not_when_its_outfit_returns(combined, library, rules, tmp_path,
                                                                            monkeypatch):
    """An outfit's poses run as one task; each is counted once, as soon as its record is on disk."""
    import time

    from lgnprep.outfits import combine as module

    out, records = combined
    lines, run_spec = [], module.run_spec

    def slow_second(spec, *args, **kwargs):
        if spec.id == records[1]["id"]:
            time.sleep(2.5)  # the progress polls the disk about every second meanwhile
            lines.append("second pose starts")
        return run_spec(spec, *args, **kwargs)

    monkeypatch.setattr(module, "run_spec", slow_second)
    module.combine(library, tmp_path / "again", poses=["rest", "walk"], count=1, seed=5, rules_path=rules,
                   log=lines.append)
    first = [k for k, line in enumerate(lines) if f"[1/2] {records[0]['id']}" in line]
    second = [k for k, line in enumerate(lines) if f"[2/2] {records[1]['id']}" in line]
    assert len(first) == 1 and len(second) == 1, lines
    assert first[0] < lines.index("second pose starts") < second[0], lines
    assert sum("/2]" in line for line in lines) == 2


def test_shrunk_shirt_is_pushed_out_only_near_the_conflict(library, anny_available):
    """Pull a patch of a shirt 1 cm into the body; the correction removes it locally."""
    from lgnprep.geometry.sdf import signed_distance
    from lgnprep.outfits.combine import plan, correct_outfit

    rules_path = Path(library).parent / "shirt_only.yaml"
    rules_path.write_text("combinations:\n  - name: shirt\n    layers: [shirt]\n")
    job = plan(library, ["t_pose"], 1, 0, rules_path=rules_path, log=lambda m: None)[0]
    body, shirt = job.layers
    v = shirt["vertices"].copy()
    sdf, closest = signed_distance(body["vertices"], body["faces"], v, return_closest=True)
    centre = v[np.argmin(np.linalg.norm(v - [0.0, 0.25, 0.2], axis=1))]  # the chest
    patch = np.linalg.norm(v - centre, axis=1) < 0.04
    normal = (v - closest) / sdf[:, None]
    v[patch] = closest[patch] - 0.01 * normal[patch]  # 1 cm inside the body
    assert np.allclose(signed_distance(body["vertices"], body["faces"], v[patch]), -0.01, atol=2e-3)
    shirt["vertices"] = v
    corrected, record = correct_outfit(job)
    pair = record["pairs"][0]
    assert pair["before"]["outer_inside_m"] == pytest.approx(0.01, abs=2e-3)
    assert record["status"] == "ok" and pair["after"]["penetration_m"] == 0.0
    moved = np.linalg.norm(corrected[1] - v, axis=1) > 1e-9
    far = np.linalg.norm(v - centre, axis=1) > 0.25
    assert moved[patch].all() and not moved[far].any()
    assert np.abs(corrected[1][far] - v[far]).max() <= 1e-9


def test_bad_inputs_get_clear_errors(library, tmp_path):
    from lgnprep.outfits.combine import combine, correct_outfit, plan

    bad = tmp_path / "rules.yaml"
    bad.write_text("combinations:\n  - name: x\n    layers: [shirt, hat]\n")
    with pytest.raises(LgnprepError, match="unknown category 'hat'"):
        combine(library, tmp_path / "o", poses=1, count=1, rules_path=bad, log=lambda m: None)
    with pytest.raises(LgnprepError, match=r"key 'poses': 9: the pose library has 7 poses \(rest, "):
        combine(library, tmp_path / "o", poses=9, count=1, log=lambda m: None)
    with pytest.raises(LgnprepError, match="unknown parameter 'height2'"):
        combine(library, tmp_path / "o", poses=1, count=1, body_params="height2=1", log=lambda m: None)
    # a garment whose faces point inwards
    flipped_lib = tmp_path / "flipped"
    shirt = load_garment(Path(library) / "shirt_short_00")
    save_garment(flipped_lib / "shirt_short_00", shirt.vertices, shirt.faces[:, ::-1], dict(shirt.meta),
                 shirt.bones, shirt.weights, shirt.bone_labels)
    rules_path = tmp_path / "shirt.yaml"
    rules_path.write_text("combinations:\n  - name: shirt\n    layers: [shirt]\n")
    job = plan(flipped_lib, ["t_pose"], 1, 0, rules_path=rules_path, log=lambda m: None)[0]
    with pytest.raises(LgnprepError, match="shirt_short_00: faces are oriented inwards"):
        correct_outfit(job)


def test_cli_combine_prints_the_table(library, rules, tmp_path, capsys):
    from lgnprep.cli import main

    code = main(["combine", str(library), "--out", str(tmp_path / "o"), "--poses", "t_pose",
                 "--count", "1", "--rules", str(rules), "--no-preview"])
    printed = capsys.readouterr().out
    assert code == 0
    assert "outfits: 1, written 1, rejected 0" in printed
    assert "coat over shirt" in printed and "max before mm" in printed
    assert main(["combine", str(library), "--out", str(tmp_path / "o"), "--poses", "9"]) == 2
    assert "--poses 9" in capsys.readouterr().err


def test_the_poses_of_an_outfit_share_one_making_pose_drape(monkeypatch, tmp_path):
    """``run_specs`` (the worker of one outfit): with the layered drape, the outfit is draped once
    in the making pose and every other pose starts from that drape; when the making pose is one of
    the outfit's own poses, its drape is the one shared (no second drape); with ``posing: skin``
    nothing is draped first."""
    from types import SimpleNamespace

    from lgnprep.outfits import combine

    calls, given = [], {}

    def making_drape(spec, **options):
        calls.append(spec.id)
        return {"vertices": ["made apart"], "record": {}, "problems": []}, 2.0, 0.0

    def run_spec(spec, out, making=None, keep=None, **options):
        given[spec.id] = making
        if keep is not None:
            keep["draped"] = ["made in its own run"]
        return {"id": spec.id, "seconds": 1.0, "drape": {"stages": [], "problems": []}}

    monkeypatch.setattr(combine, "making_drape", making_drape)
    monkeypatch.setattr(combine, "run_spec", run_spec)
    specs = [SimpleNamespace(id=f"o0001_{pose}", pose=pose) for pose in ("rest", "walk")]
    records = combine.run_specs(specs, tmp_path, drape=object())
    assert calls == ["o0001_rest"] and [r["id"] for r in records] == ["o0001_rest", "o0001_walk"]
    assert given["o0001_rest"]["vertices"] == given["o0001_walk"]["vertices"] == ["made apart"]
    assert [r["seconds"] for r in records] == [2.0, 2.0]  # the making drape's 2 s shared out
    calls.clear()
    given.clear()
    specs.append(SimpleNamespace(id="o0001_t_pose", pose="t_pose"))
    combine.run_specs(specs, tmp_path, drape=object())
    assert calls == [] and given["o0001_t_pose"] is None
    assert given["o0001_rest"]["vertices"] == ["made in its own run"]
    given.clear()
    combine.run_specs(specs[:2], tmp_path, drape=None)
    assert calls == [] and given == {"o0001_rest": None, "o0001_walk": None}
    # an outfit whose garments cannot be draped (no patterns) is tried once, not once per pose
    monkeypatch.setattr(combine, "making_drape", lambda spec, **options: (calls.append(spec.id), None, 0.0, 0.0)[1:])
    combine.run_specs(specs[:2], tmp_path, drape=object())
    assert calls == ["o0001_rest"] and given == {"o0001_rest": None, "o0001_walk": None}


def test_a_spec_in_the_making_pose_keeps_its_outfit_name():
    import dataclasses

    from lgnprep.outfits.posing import making_spec

    @dataclasses.dataclass(frozen=True)
    class Spec:
        id: str
        pose: str

    made = making_spec(Spec("o0004_knee_bent", "knee_bent"))
    assert (made.id, made.pose) == ("o0004_t_pose", "t_pose")


def test_a_tucked_garment_is_gathered_under_the_held_waist_that_covers_it():
    """:func:`lgnprep.outfits.combine.cinch` on closed forms: a waist ring of radius 15 cm at
    y = 0 and its skirt, an open tube of the same radius hanging 40 cm below it; a shirt tube of
    16.5 cm from 10 cm above to 50 cm below. The shirt is drawn in to the ring's radius less the
    gap from the ring's height down to 21 cm below it (to the skirt's, which is the ring's), not
    at all 4 cm above it or 25 cm below it, monotonically between; cloth inside already stays.
    Where the ray from the axis meets the cover near the centre first (a pant's inner leg: a
    5 cm tube inside), nothing below the ring moves; without a cover, only what is at or above
    the ring. A shirt of 20 cm is drawn in by at most ``CINCH_MOST`` (3 cm)."""
    from lgnprep.outfits.combine import CINCH_BAND, CINCH_DEPTH, CINCH_MOST, cinch
    from tests.garments.test_fit import _tube

    radius, gap = 0.15, 0.011
    angle = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False)
    ring = np.c_[radius * np.cos(angle), np.zeros(24), radius * np.sin(angle)]
    skirt_v, skirt_f = _tube(radius=radius, height=0.4, around=240, up=8)
    skirt_v[:, 1] -= 0.4
    shirt, _ = _tube(radius=0.165, height=0.6, around=60, up=120)
    shirt[:, 1] -= 0.5
    shirt = np.vstack([shirt, [[0.1, -0.1, 0.0]]])  # inside already
    out, moved = cinch(shirt, ring, gap, (skirt_v, skirt_f))
    r = np.hypot(out[:, 0], out[:, 2])
    y = shirt[:, 1]
    full = (y <= 1e-9) & (y >= -(CINCH_DEPTH - 0.04))
    full[-1] = False
    assert np.allclose(r[full], radius - gap, atol=1e-4)
    still = (y > CINCH_BAND - 1e-9) | (y < -CINCH_DEPTH + 1e-9)
    assert np.allclose(out[still], shirt[still]) and out[-1] == pytest.approx(shirt[-1])
    assert moved == int((np.linalg.norm(out - shirt, axis=1) > 1e-9).sum()) > full.sum()
    assert np.allclose(out[:, 1], shirt[:, 1])  # drawn in, not up or down
    columns = r[:-1].reshape(-1, 60)[:, 0]  # one column of the tube, bottom to top
    ys = shirt[:-1:60, 1]
    above, below = ys > 0, (ys < 0) & (ys > -CINCH_DEPTH)
    assert np.all(np.diff(columns[above]) >= -1e-12) and np.all(np.diff(columns[below]) <= 1e-12)

    leg_v, leg_f = _tube(radius=0.05, height=0.4, around=60, up=8)
    leg_v[:, 1] -= 0.4
    pant = (np.vstack([skirt_v, leg_v]), np.vstack([skirt_f, leg_f + len(skirt_v)]))
    out, _ = cinch(shirt, ring, gap, pant)
    assert np.allclose(out[y < -1e-6], shirt[y < -1e-6])
    assert np.allclose(np.hypot(out[np.abs(y) < 1e-9, 0], out[np.abs(y) < 1e-9, 2]), radius - gap)
    out, _ = cinch(shirt, ring, gap)
    assert np.allclose(out[y < -1e-6], shirt[y < -1e-6]) and not np.allclose(out[y >= 0], shirt[y >= 0])
    wide = shirt[:-1] * [0.2 / 0.165, 1.0, 0.2 / 0.165]
    out, _ = cinch(wide, ring, gap, (skirt_v, skirt_f))
    assert CINCH_MOST == 0.03 and np.allclose(np.hypot(out[full[:-1], 0], out[full[:-1], 2]), 0.2 - CINCH_MOST)
