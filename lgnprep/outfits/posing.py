"""Posing an outfit (in the worker that makes it): the body in the pose, every garment moved
onto it (MakeHuman garments refitted from their ``.mhclo`` rows, others carried along the body's
shape change, then posed by their skinning weights, untangled), the
hair, as a frozen :class:`OutfitJob`. Bodies, posed garments and hair are cached per process."""

from dataclasses import dataclass, replace

import igl
import numpy as np

from lgnprep.appearance.fabric import fabric_for_skin
from lgnprep.appearance.hair import hair_mesh, pose_hair
from lgnprep.body.anny_body import blend_rotations, check_phenotype, make_body
from lgnprep.categories import BODY, variant_of
from lgnprep.garments import makehuman
from lgnprep.garments.library import check_bone_labels
from lgnprep.garments.synth import MAKING_POSE
from lgnprep.garments.skinning import pose_garment
from lgnprep.geometry.triangles import barycentric
from lgnprep.geometry.untangle import untangle
from lgnprep.outfits.layered import grade_pattern
from lgnprep.run.bounded import Bounded


@dataclass(frozen=True)
class OutfitJob:
    """One outfit on its posed body, ready for the correction. ``layers``: a dict per layer,
    the body first (``category``, ``name``, ``source``, ``sha256``, ``vertices``, ``faces``; a
    garment also ``variant``, ``licence``, ``library_path``, ``skinned``, ``uv``, ``fabric``,
    ``posing``)."""

    id: str
    combination: str
    pose: str
    covers: tuple  # ((outer, inner), ...)
    seed: int
    outfit_seed: int
    body: dict  # the body's metadata (model, phenotype, pose)
    layers: list
    appearance: dict
    hair: tuple  # (vertices, faces)


class BodyCache:
    """``make_body`` results by (phenotype, pose): each is needed by many garments (the most
    recent 32 kept)."""

    def __init__(self, size=32):
        self._bodies = Bounded(size)

    def get(self, phenotype, pose):
        phenotype = check_phenotype(phenotype)
        key = (tuple(sorted(phenotype.items())), pose)
        return self._bodies.get(key, lambda: make_body(phenotype, pose))


def dress_garment(garment, phenotype, pose, bodies):
    """The garment's vertices on the body of ``phenotype`` in ``pose`` (faces unchanged).

    * MakeHuman garments (with ``mhclo`` rows) are refitted to the target body's rest shape
      exactly as MakeHuman does, then posed by skinning from the rest pose.
    * Other garments are bound to the body they were made or imported on. If the target
      phenotype differs, each vertex follows the body's shape change at its closest body point
      (barycentric blend of the per-vertex body displacement, same pose), then it is posed.
    """
    target = bodies.get(phenotype, pose)
    check_bone_labels(garment, target.bone_labels)
    if garment.mhclo:
        rest = bodies.get(phenotype, "rest")
        fitted = makehuman.fit(garment.mhclo, rest.full_rest_vertices)
        return pose_garment(fitted, garment.bones, garment.weights, rest, target)
    vertices, target_bound = carry_to_phenotype(garment, phenotype, bodies)
    return pose_garment(vertices, garment.bones, garment.weights, target_bound, target)


def carry_to_phenotype(garment, phenotype, bodies):
    """``(vertices (V, 3), body)``: a garment bound to the body it was made or imported on,
    carried to the body of ``phenotype`` in the same pose (each vertex following the body's
    shape change at its closest body point), and that body. The same vertices when the bodies
    are the same."""
    spec = garment.meta["body"]
    bound = bodies.get(spec["phenotype"], spec["pose"])
    target_bound = bodies.get(phenotype, spec["pose"])
    vertices = garment.vertices
    if not np.array_equal(bound.vertices, target_bound.vertices):
        _, face, closest = igl.point_mesh_squared_distance(vertices, bound.vertices, bound.faces)
        tri = bound.faces[face]
        bary = barycentric(closest, bound.vertices[tri])
        shift = target_bound.vertices - bound.vertices
        vertices = vertices + np.einsum("nk,nkd->nd", bary, shift[tri])
    return vertices, target_bound


def graded_pattern(garment, phenotype, bodies):
    """``(pattern (F, 3, 2), graded)``: a cloth garment's pattern graded for the body of
    ``phenotype`` (:func:`lgnprep.outfits.layered.grade_pattern`), or its own pattern (``graded``
    False) when that is the body it was made on; ``(None, False)`` for a garment without one."""
    if garment.pattern is None or garment.mhclo:
        return None, False
    moved, _ = carry_to_phenotype(garment, phenotype, bodies)
    if np.array_equal(moved, garment.vertices):
        return garment.pattern, False
    return grade_pattern(garment.pattern, garment.faces, garment.vertices, moved), True


class PosedGarments:
    """Garments dressed on a body in a pose, untangled: ``(skinned, untangle report)`` by
    (garment, phenotype, pose), computed once while kept (many outfits share a garment; the
    most recent 64 kept)."""

    def __init__(self, bodies, size=64):
        self.bodies = bodies
        self._posed = Bounded(size)

    def get(self, garment, phenotype, pose):
        key = (*key_of(garment, phenotype), pose)

        def make():
            skinned = dress_garment(garment, phenotype, pose, self.bodies)
            return skinned, untangle(skinned, garment.faces)

        return self._posed.get(key, make)


class Posing:
    """What posing an outfit needs, cached: bodies, posed garments, hair meshes."""

    def __init__(self):
        self.bodies = BodyCache()
        self.garments = PosedGarments(self.bodies)
        self.hairs = Bounded(8)
        self.patterns = Bounded(64)  # graded patterns by (garment, phenotype)


def key_of(garment, phenotype):
    """A cache key of a garment on a phenotype."""
    return garment.id, tuple(sorted(check_phenotype(phenotype).items()))


def pose_job(spec, posing):
    """The :class:`OutfitJob` of ``spec`` (an :class:`~lgnprep.outfits.plan.OutfitSpec`): the body
    in the pose, every garment moved onto it (MakeHuman garments refitted from their ``.mhclo``
    rows, others carried along the body's shape change, then posed by their skinning weights)
    and untangled. ``posing``: a :class:`Posing` (its caches are shared by the outfits one
    process makes)."""
    phenotype, pose, appearance = spec.phenotype, spec.pose, spec.appearance
    bodies = posing.bodies
    key = (tuple(sorted(check_phenotype(phenotype).items())), appearance["hair"]["style"])
    hair = posing.hairs.get(key, lambda: hair_mesh(bodies.get(phenotype, "rest"), appearance["hair"]["style"]))
    body = bodies.get(phenotype, pose)
    layers = [{
        "category": BODY, "name": BODY, "source": "anny", "sha256": None,
        "vertices": body.vertices, "faces": body.faces,
    }]
    for garment in spec.garments:
        skinned, tangle = posing.garments.get(garment, phenotype, pose)
        layers.append({
            "category": garment.category, "name": garment.id,
            "variant": variant_of(garment.meta),
            "source": f"{garment.id} ({garment.meta['source']})",
            "licence": garment.meta.get("licence"),
            "library_path": str(garment.path), "sha256": garment.meta["sha256"],
            "vertices": tangle.vertices, "faces": garment.faces, "skinned": skinned,
            "uv": garment.uv, "fabric": fabric_for_skin(garment.fabric, appearance["skin_rgb"]),
            "pattern": posing.patterns.get(key_of(garment, phenotype),
                                           lambda: graded_pattern(garment, phenotype, bodies)),
            "posing": {"skinned_self_intersecting_faces": tangle.faces_before,
                       "posed_self_intersecting_faces": tangle.faces_after,
                       "posing_untangle_rounds": tangle.rounds,
                       "posing_untangled_vertices": tangle.moved_vertices},
        })
    return OutfitJob(
        id=spec.id, combination=spec.combination, pose=pose, covers=spec.covers, seed=spec.seed,
        outfit_seed=spec.outfit_seed, body={"model": "anny", **body.metadata, "phenotype": body.phenotype},
        layers=layers, appearance=appearance, hair=(pose_hair(hair[0], bodies.get(phenotype, "rest"), body), hair[1]))




def making_spec(spec):
    """The spec of ``spec``'s outfit in the making pose (:data:`~lgnprep.garments.synth.MAKING_POSE`,
    where the library's garments were draped): the layered drape dresses the body there first,
    then moves it into each pose (:func:`body_motion`)."""
    base = spec.id[:-len(spec.pose) - 1] if spec.id.endswith("_" + spec.pose) else spec.id
    return replace(spec, pose=MAKING_POSE, id=f"{base}_{MAKING_POSE}")


def smoothstep(t):
    """``3t^2 - 2t^3``: from 0 to 1 with no speed at either end."""
    return t * t * (3.0 - 2.0 * t)


def body_motion(phenotype, start, end, frames):
    """``(frames, V, 3)``: the body of ``phenotype`` moving from pose ``start`` to pose ``end``,
    one body per frame (frame k a ``smoothstep(k / frames)`` of the way, every bone's rotation
    interpolated and the body posed by anny, so that limbs swing on arcs and keep their length);
    the body in ``end`` itself comes after the last."""
    return np.stack([make_body(phenotype, f"{start}->{end}", rotations=blend_rotations(start, end, smoothstep(k / frames))).vertices
                     for k in range(frames)])
