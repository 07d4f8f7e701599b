"""Contact between two layers' surfaces: signed distance with where it is meaningful on an
open garment, "truly inside" by the winding number, edges of one mesh crossing the other, and
the penetration of a pair measured both ways (see ``docs/outfits.md``). The intersection
correction (:mod:`lgnprep.outfits.correct`) and the evaluation of predicted layers
(:mod:`lgnprep.net.evaluate`) use them.

Inside :func:`shared_work` the distance and crossing queries the verification repeats are
shared by content (the digest of the surfaces' vertex and face bytes and of the query points),
so the verification of a pair reads the values the correction's last iteration computed on the
same arrays instead of computing them again (the same function of the same bytes: the same
values).
"""

import contextlib
import hashlib
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph

from lgnprep.geometry.rays import segment_hits
from lgnprep.geometry.sdf import DistanceTree
from lgnprep.geometry.topology import edge_incidence
from lgnprep.geometry.triangles import barycentric
from lgnprep.geometry.winding import Winding

#: A crossing or penetration below this is "zero" (SPEC: generated outfits must reach 1e-4 m).
PENETRATION_TOLERANCE = 1e-4
#: Barycentric tolerance for "the closest point lies on the boundary of an open surface".
_BOUNDARY_TOL = 1e-6


#: What a Surface builds on first use for its vertices (dropped by ``with_vertices``).
_CACHED = ("_key", "_distance_tree", "_ray_engine", "_winding", "_segments")


def _digest(*arrays):
    """16 bytes naming the exact content (dtype, shape, bytes) of ``arrays``."""
    h = hashlib.blake2b(digest_size=16)
    for array in arrays:
        array = np.ascontiguousarray(array)
        h.update(f"{array.dtype.str}{array.shape}".encode())
        h.update(array.data)
    return h.digest()


class _Shared:
    """The last ``size`` query results by content key (least recently used dropped first), kept
    only inside :func:`shared_work`."""

    def __init__(self, size):
        self.size = size
        self.items = OrderedDict()
        self.remembered = {}  # surface key -> the RememberedDistance queries to it (their current state)
        self.active = 0

    def get(self, key):
        if key not in self.items:
            return None
        self.items.move_to_end(key)
        return self.items[key]

    def put(self, key, value):
        if self.active:
            self.items[key] = value
            while len(self.items) > self.size:
                self.items.popitem(last=False)
        return value


#: Query results by (what, surface contents, points content), returned as copies. (Sharing the
#: trees and ray engines too was measured: 200 MB more per worker, no faster.)
_RESULTS = _Shared(48)


@contextlib.contextmanager
def shared_work():
    """Within this block (one outfit's correction and verification), the distance and crossing
    queries are shared by content; all of it is dropped when the outermost block ends (a
    worker's memory stays that of one outfit)."""
    _RESULTS.active += 1
    try:
        yield
    finally:
        _RESULTS.active -= 1
        if not _RESULTS.active:
            _RESULTS.items.clear()
            _RESULTS.remembered.clear()


def _copies(result):
    return tuple(array.copy() for array in result)


@dataclass
class Surface:
    """A layer's triangle mesh with the connectivity the correction needs.

    ``closed`` is True for the body (a watertight 2-manifold: every point is covered by the
    sign of its distance) and False for an open garment, whose boundary (hem, cuffs, neck)
    bounds where it covers anything.
    """

    vertices: np.ndarray
    faces: np.ndarray
    closed: bool
    edges: np.ndarray = field(init=False, repr=False)
    boundary_vertex: np.ndarray = field(init=False, repr=False)
    boundary_opposite: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        self.vertices = np.ascontiguousarray(self.vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(self.faces, dtype=np.int64)
        self.edges, count, _ = edge_incidence(self.faces)
        boundary = self.edges[count == 1]
        self.boundary_vertex = np.zeros(len(self.vertices), dtype=bool)
        self.boundary_vertex[boundary.ravel()] = True
        # boundary_opposite[f, k]: the edge of face f opposite its corner k is a boundary edge
        stride = len(self.vertices) + 1
        opposite = np.sort(self.faces[:, [[1, 2], [2, 0], [0, 1]]], axis=2)  # (F, 3, 2)
        self.boundary_opposite = np.isin(opposite[..., 0] * stride + opposite[..., 1],
                                         boundary[:, 0] * stride + boundary[:, 1])

    def with_vertices(self, vertices):
        copy = Surface.__new__(Surface)
        copy.__dict__.update(self.__dict__)
        for key in _CACHED:  # built for the old vertices
            copy.__dict__.pop(key, None)
        copy.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        return copy

    @property
    def key(self):
        """Content key of this surface (vertices, faces, closed), computed on first use."""
        return self._cached("_key", lambda: _digest(self.vertices, self.faces, np.array(self.closed)))

    def _cached(self, key, make):
        if key not in self.__dict__:
            self.__dict__[key] = make()
        return self.__dict__[key]

    def distance_tree(self):
        """:class:`~lgnprep.geometry.sdf.DistanceTree` of this surface, built on first use (an
        inner layer is queried a few times in every iteration of a garment's correction)."""

        return self._cached("_distance_tree", lambda: DistanceTree(self.vertices, self.faces))

    def ray_engine(self):
        """trimesh's embree intersector of this surface, built on first use."""
        import trimesh

        return self._cached("_ray_engine", lambda: trimesh.Trimesh(self.vertices, self.faces, process=False).ray)

    def winding(self, points):
        """Fast winding numbers at ``points``, the hierarchy built on first use
        (:class:`~lgnprep.geometry.winding.Winding`: the values of ``igl.fast_winding_number``)."""

        return self._cached("_winding", lambda: Winding(self.vertices, self.faces))(points)

    def segments(self):
        """Every edge as a segment: ``(start (E, 3), end (E, 3), unit direction (E, 3), length
        (E,))``, built on first use (an inner layer's edges are tested against the garment in
        every iteration of its correction)."""

        def make():
            start, end = self.vertices[self.edges[:, 0]], self.vertices[self.edges[:, 1]]
            length = np.linalg.norm(end - start, axis=1)
            return start, end, (end - start) / np.maximum(length, 1e-300)[:, None], length

        return self._cached("_segments", make)

    def face_normals(self):
        tri = self.vertices[self.faces]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        return normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-30)


def distance_to(surface, points):
    """Signed distance from ``points`` to a layer, with where it is meaningful.

    Returns
    -------
    distance : (N,) float64
        Positive on the outer side (outside the body, or on the outward side of the cloth).
    covered : (N,) bool
        The closest point is an interior point of the surface (always for a closed surface;
        for an open garment, not on its boundary): only there does the sign say inside/outside.
    normal : (N, 3) float64
        Unit direction in which the distance grows, at the closest point.
    """
    points = np.ascontiguousarray(points, dtype=np.float64)
    if len(points) == 0:
        return np.zeros(0), np.zeros(0, dtype=bool), np.zeros((0, 3))
    distance, face, closest, pseudo = surface.distance_tree().query(points)
    offset = points - closest
    length = np.linalg.norm(offset, axis=1)
    normal = np.where(
        (length > 1e-12)[:, None],
        offset / np.maximum(length, 1e-300)[:, None] * np.sign(distance)[:, None],
        pseudo / np.maximum(np.linalg.norm(pseudo, axis=1, keepdims=True), 1e-300),
    )
    if surface.closed:
        return distance, np.ones(len(points), dtype=bool), normal
    bary = barycentric(closest, surface.vertices[surface.faces[face]])
    on_edge = (bary < _BOUNDARY_TOL) & surface.boundary_opposite[face]
    on_vertex = (bary > 1 - _BOUNDARY_TOL) & surface.boundary_vertex[surface.faces[face]]
    covered = ~(on_edge | on_vertex).any(axis=1)
    return distance, covered, normal


def shared_distance_to(surface, points):
    """:func:`distance_to`, or the copy of its result for the same surface and point bytes if
    one was computed recently (the current state of a :class:`RememberedDistance`, or an earlier call)."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    if not _RESULTS.active:
        return distance_to(surface, points)
    for remembered in _RESULTS.remembered.get(surface.key, ()):
        if remembered.points.shape == points.shape and np.array_equal(remembered.points, points):
            return _copies(remembered.result)
    key = ("distance", surface.key, _digest(points))
    result = _RESULTS.get(key)
    if result is None:
        result = _RESULTS.put(key, distance_to(surface, points))
    return _copies(result)


class RememberedDistance:
    """:func:`distance_to` one surface from a point set that mostly stays put between calls (a
    garment under correction: vertices farther than ``rings`` edges from every conflict never
    move): only the rows whose point changed, bit for bit, are queried again. Each point's
    result does not depend on the others queried with it, so the values are the same. Inside
    :func:`shared_work` its current state is shared (:func:`shared_distance_to` finds it)."""

    def __init__(self, surface):
        self.surface = surface
        self.points = None

    def __call__(self, points):
        if self.points is None or self.points.shape != points.shape:
            self.points = points.copy()
            self.result = list(shared_distance_to(self.surface, points))
            if _RESULTS.active:
                _RESULTS.remembered.setdefault(self.surface.key, []).append(self)
        else:
            changed = np.flatnonzero((points != self.points).any(axis=1))
            if len(changed):
                for stored, new in zip(self.result, distance_to(self.surface, points[changed])):
                    stored[changed] = new
                self.points[changed] = points[changed]
        return _copies(self.result)


def truly_inside(surface, points, distance):
    """Points on the inner side of ``surface`` that are inside its volume.

    For an open garment the sign of the closest-point distance is local: a point beside the
    inner face of a sleeve, far from it, can have a negative distance without being inside the
    garment. Inside is where the generalized winding number exceeds 0.5 (the garment's winding
    occupancy, SPEC.md); for the closed body the sign is exact.
    """
    inside = distance < 0
    if surface.closed or not inside.any():
        return inside
    index = np.flatnonzero(inside)
    inside[index] = surface.winding(points[index]) > 0.5
    return inside


def crossing_edges(edges_of, faces_of):
    """Edges of one mesh that pass through a face of another (embree ray casts; a recent result
    for the same two surfaces' bytes is returned again, as a copy).

    Parameters
    ----------
    edges_of : Surface
        The mesh whose edges are tested.
    faces_of : Surface
        The mesh whose triangles are tested.

    Returns
    -------
    edge : (K,) int64
        Rows of ``edges_of.edges`` that cross.
    face : (K,) int64
        The first face of ``faces_of`` each one crosses.
    location : (K, 3) float64
        Where.
    """
    if not _RESULTS.active:
        return _crossing_edges(edges_of, faces_of, faces_of.ray_engine())
    key = ("crossing", edges_of.key, faces_of.key)
    result = _RESULTS.get(key)
    if result is None:
        result = _RESULTS.put(key, _crossing_edges(edges_of, faces_of, faces_of.ray_engine()))
    return _copies(result)


def _crossing_edges(edges_of, faces_of, engine):
    start, end, direction, length = edges_of.segments()
    # an edge wholly outside the other mesh's bounding box crosses none of its faces: its ray's
    # hits all lie beyond the edge's end, which the test below drops anyway (same result, fewer rays)
    low, high = faces_of.vertices.min(axis=0), faces_of.vertices.max(axis=0)
    apart = ((np.maximum(start, end) < low) | (np.minimum(start, end) > high)).any(axis=1)
    ok = (length > 0) & ~apart
    index = np.flatnonzero(ok)
    if len(index) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3))
    face, ray, location = segment_hits(engine, start[index], direction[index], length[index], multiple_hits=False)
    ray = index[np.asarray(ray, dtype=np.int64)]
    hit = np.linalg.norm(location - start[ray], axis=1) < length[ray]
    order = np.argsort(ray[hit], kind="stable")
    return ray[hit][order], np.asarray(face, dtype=np.int64)[hit][order], np.asarray(location)[hit][order]


@dataclass
class PairReport:
    """Measured contact between an outer layer ``j`` and a layer ``i`` it covers."""

    penetration_m: float  # max of the two depths below
    outer_inside_m: float  # deepest outer vertex inside the inner layer (covered region)
    inner_outside_m: float  # deepest inner vertex that crossed to the outer side of the outer layer
    crossings: int  # edges of either mesh passing through the other
    min_gap_m: float  # smallest distance of an outer vertex outside the inner layer (covered region)

    def as_dict(self):
        return {k: (float(v) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def _patches_through(inner, candidate, crossing):
    """Of ``inner``'s ``candidate`` vertices (bool), those on a connected patch of candidates that
    holds an end of one of the ``crossing`` edges (indices into ``inner.edges``): the patches
    that pass through the other surface."""
    n = len(inner.vertices)
    a, b = inner.edges[:, 0], inner.edges[:, 1]
    keep = candidate[a] & candidate[b]
    graph = scipy.sparse.coo_matrix((np.ones(keep.sum()), (a[keep], b[keep])), shape=(n, n))
    _, label = scipy.sparse.csgraph.connected_components(graph, directed=False)
    seeds = inner.edges[crossing].ravel()
    seeds = seeds[candidate[seeds]]
    return np.isin(label, np.unique(label[seeds])) & candidate


def beside_vertices(inner, cover, outside):
    """Vertices of ``inner`` (a :class:`Surface`) that lie outside ``cover`` (a garment's
    Surface; ``outside``: bool per vertex of ``inner``, e.g. its SDF to the cover's watertight
    remesh > 0) on a connected patch of such vertices that never passes through the cover's
    cloth: no edge of the patch's vertices crosses a face of ``cover``. An arm beside a
    sleeveless coat is such a patch (it leaves the coat through the armhole, where no cloth is);
    a body poking through the coat is not. The same patch rule as :func:`penetration`'s.

    Nor is a patch whose cover lies inside it: a vertex stays beside only where the cover's
    vertex nearest to it is outside ``inner`` (winding number of ``inner`` below 0.5), so that a
    wide tube listed under a narrow one inside it (the layers swapped) is not excused."""
    outside = np.asarray(outside, dtype=bool)
    crossing, _, _ = crossing_edges(inner, cover)
    beside = outside & ~_patches_through(inner, outside, crossing)
    if beside.any():
        from scipy.spatial import cKDTree

        from lgnprep.geometry.winding import winding_number

        candidates = np.flatnonzero(beside)
        _, nearest = cKDTree(cover.vertices).query(inner.vertices[candidates])
        points, back = np.unique(nearest, return_inverse=True)
        enclosed = winding_number(inner.vertices, inner.faces, cover.vertices[points]) >= 0.5
        beside[candidates[enclosed[back.ravel()]]] = False
    return beside


def penetration(outer, inner):
    """Max penetration depth of ``inner`` through ``outer`` (SPEC.md), measured two ways.

    * ``outer_inside_m``: the deepest vertex of the outer layer inside the inner layer: on its
      inner side where its sign is meaningful (closest point not on its boundary) and, for a
      garment, inside its volume (winding number > 0.5);
    * ``inner_outside_m``: the deepest vertex of the inner layer on the outward side of the
      outer garment, counted only in the connected patches of such vertices that actually pass
      through the outer garment (contain an endpoint of a crossing edge). A hand beside a
      shirt's hem is on the outer side too but never crossed it: that is not penetration.

    ``penetration_m`` is the larger one; with no crossing and no outer vertex inside, it is 0.
    """
    d_outer, covered_outer, _ = shared_distance_to(inner, outer.vertices)
    inside = covered_outer & truly_inside(inner, outer.vertices, d_outer)
    outer_inside = float(-d_outer[inside].min()) if inside.any() else 0.0
    gaps = d_outer[covered_outer]
    min_gap = float(gaps.min()) if len(gaps) else float("inf")

    inner_edges, _, _ = crossing_edges(inner, outer)
    outer_edges, _, _ = crossing_edges(outer, inner)
    crossings = int(len(inner_edges) + len(outer_edges))

    inner_outside = 0.0
    if len(inner_edges):
        e, covered, _ = shared_distance_to(outer, inner.vertices)
        candidate = covered & (e > 0)
        crossed = _patches_through(inner, candidate, inner_edges)
        if crossed.any():
            inner_outside = float(e[crossed].max())
    return PairReport(
        penetration_m=max(outer_inside, inner_outside), outer_inside_m=outer_inside,
        inner_outside_m=inner_outside, crossings=crossings, min_gap_m=min_gap,
    )


def first_hit_distances(vertices, faces, origins, directions, lengths):
    """``(N,)``: how far along each segment ``origin + t unit(direction)``, ``0 <= t <= length``,
    it first meets the mesh ``(vertices, faces)`` (embree, :func:`~lgnprep.geometry.rays.segment_hits`); ``inf`` where
    it does not."""
    import trimesh
    from trimesh.ray.ray_pyembree import RayMeshIntersector

    origins = np.asarray(origins, np.float64)
    hit = np.full(len(origins), np.inf)
    if not len(origins):
        return hit
    mesh = trimesh.Trimesh(np.asarray(vertices, np.float64), np.asarray(faces, np.int64), process=False)
    _, ray, location = segment_hits(RayMeshIntersector(mesh), origins, directions, lengths, multiple_hits=False)
    distance = np.linalg.norm(location - origins[ray], axis=1)
    np.minimum.at(hit, ray, np.where(distance <= np.asarray(lengths, np.float64)[ray] + 1e-9, distance, np.inf))
    return hit
