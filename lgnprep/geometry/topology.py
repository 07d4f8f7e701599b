"""Combinatorial facts about a triangle mesh: edges, boundary loops, components, genus."""

from dataclasses import asdict, dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.csgraph


@dataclass(frozen=True)
class MeshTopology:
    """Counts describing a triangle mesh's connectivity."""

    vertices: int
    faces: int
    edges: int
    boundary_edges: int
    boundary_loops: int
    non_manifold_edges: int
    inconsistent_edges: int
    components: int
    euler_characteristic: int
    genus: int

    @property
    def is_closed(self):
        """Every edge has exactly two faces."""
        return self.boundary_edges == 0 and self.non_manifold_edges == 0

    @property
    def is_edge_manifold(self):
        """No edge has more than two faces and neighbouring faces agree in orientation."""
        return self.non_manifold_edges == 0 and self.inconsistent_edges == 0

    def as_dict(self):
        return asdict(self)


def edge_incidence(faces):
    """Unique undirected edges of a triangle mesh and how many faces use each.

    Parameters
    ----------
    faces : (F, 3) int

    Returns
    -------
    edges : (E, 2) int64
        Sorted vertex pairs.
    face_count : (E,) int64
        Faces incident to each edge.
    direction_sum : (E,) int64
        Sum over incident faces of +1 when the face traverses the edge low-to-high, -1 otherwise;
        0 for an interior edge of a consistently oriented mesh.
    """
    faces = np.asarray(faces, dtype=np.int64)
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)  # (3F, 2)
    forward = directed[:, 0] < directed[:, 1]
    undirected = np.sort(directed, axis=1)
    stride = int(faces.max()) + 1
    keys, inverse, face_count = np.unique(
        undirected[:, 0] * stride + undirected[:, 1], return_inverse=True, return_counts=True
    )
    edges = np.stack([keys // stride, keys % stride], axis=1)
    direction_sum = np.bincount(
        inverse.reshape(-1), weights=np.where(forward, 1, -1), minlength=len(edges)
    ).astype(np.int64)
    return edges, face_count.astype(np.int64), direction_sum


def boundary_edges(faces):
    """Edges with exactly one incident face, ``(B, 2) int64`` (sorted vertex pairs)."""
    edges, count, _ = edge_incidence(faces)
    return edges[count == 1]


def _count_components(n_nodes, pairs):
    if len(pairs) == 0:
        return n_nodes, np.arange(n_nodes)
    graph = scipy.sparse.coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n_nodes, n_nodes)
    )
    return scipy.sparse.csgraph.connected_components(graph, directed=False)


def face_components(faces):
    """Label of the connected component (through shared vertices) of each face, ``(F,) int64``."""
    faces = np.asarray(faces, dtype=np.int64)
    n_vertices = int(faces.max()) + 1
    _, vertex_label = _count_components(n_vertices, faces[:, [0, 1, 1, 2]].reshape(-1, 2))
    _, compact = np.unique(vertex_label[faces[:, 0]], return_inverse=True)
    return compact.reshape(-1).astype(np.int64)


def mesh_topology(faces, n_vertices=None):
    """Counts of a triangle mesh's connectivity.

    Parameters
    ----------
    faces : (F, 3) int
    n_vertices : int, optional
        Number of vertices (defaults to ``faces.max() + 1``); unreferenced ones are not counted.

    Returns
    -------
    MeshTopology
        ``boundary_loops`` counts connected chains of boundary edges; ``genus`` is derived from
        the Euler characteristic per component as ``(2 C - chi - loops) / 2`` and is only
        meaningful for an edge-manifold mesh.
    """
    faces = np.asarray(faces, dtype=np.int64)
    n_vertices = int(faces.max()) + 1 if n_vertices is None else int(n_vertices)
    used = np.unique(faces)
    edges, count, direction = edge_incidence(faces)
    boundary = edges[count == 1]
    if len(boundary):
        boundary_vertices, local = np.unique(boundary, return_inverse=True)
        loops, _ = _count_components(len(boundary_vertices), local.reshape(-1, 2))
    else:
        loops = 0
    components = int(face_components(faces).max()) + 1
    euler = len(used) - len(edges) + len(faces)
    return MeshTopology(
        vertices=len(used),
        faces=len(faces),
        edges=len(edges),
        boundary_edges=int(np.count_nonzero(count == 1)),
        boundary_loops=int(loops),
        non_manifold_edges=int(np.count_nonzero(count > 2)),
        inconsistent_edges=int(np.count_nonzero((count == 2) & (direction != 0))),
        components=components,
        euler_characteristic=int(euler),
        genus=int((2 * components - euler - loops) // 2),
    )
