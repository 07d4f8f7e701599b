"""Hits of line segments on a triangle mesh, through trimesh's embree intersector.

trimesh casts rays to infinity: for a segment (a grid edge, a mesh edge) every hit past its end
is found, located and then thrown away, and with ``multiple_hits`` a ray walks through every
sheet of the mesh behind it. Here embree's ray length is set to the segment's (plus a slack
that covers float32 rounding, in embree's scaled units), so it stops there. The loop over
successive hits is trimesh's (the same offsets past each hit, the same stuck-ray doubling, the
same float64 plane intersection for the locations): every hit within a segment is the one
trimesh finds, in the same order (``tests/geometry/test_rays.py`` compares them).
"""

import numpy as np

#: Slack of embree's ray length over the segment's, in its scaled units (trimesh scales a mesh
#: to about 100 across): about 1e-5 of the mesh, far above float32 rounding.
SLACK = 1e-3


def _bounded_scene(engine):
    wrap = getattr(engine, "_scene", None)
    return wrap if all(hasattr(wrap, name) for name in ("run", "scale")) else None


def segment_hits(engine, origins, directions, lengths, multiple_hits=True, max_hits=100):
    """Faces hit by segments ``origin + t direction``, ``0 <= t <= length`` (and a little beyond:
    callers compare the location with their own end).

    Parameters
    ----------
    engine : trimesh.ray.ray_pyembree.RayMeshIntersector
    origins, directions : (N, 3) float
        Directions need not be unit.
    lengths : (N,) float
        Length of each segment along its unit direction.
    multiple_hits : bool
        Every hit along each segment (True) or its first (False).

    Returns
    -------
    face : (M,) int64
    ray : (M,) int64
    location : (M, 3) float64
        trimesh's ``intersects_id(..., return_locations=True)`` restricted to the segments.
        Where the intersector lacks the internals relied on, trimesh's unbounded call itself.
    """
    import trimesh

    wrap = _bounded_scene(engine)
    if wrap is None:
        face, ray, location = engine.intersects_id(origins, directions, multiple_hits=multiple_hits,
                                                   return_locations=True)
        return np.asarray(face, np.int64), np.asarray(ray, np.int64), np.asarray(location, np.float64)
    module = trimesh.ray.ray_pyembree
    ray_origins = np.array(origins, dtype=np.float64)
    ray_directions = trimesh.util.unitize(np.array(directions, dtype=np.float64))
    ends = ray_origins + ray_directions * np.asarray(lengths, dtype=np.float64)[:, None]
    base_offset = max(getattr(module, "_ray_offset_floor", 1e-8),
                      engine.mesh.scale * getattr(module, "_ray_offset_factor", 1e-6))
    ray_offsets = ray_directions * base_offset
    plane_origins = engine.mesh.triangles[:, 0, :]
    plane_normals = engine.mesh.face_normals
    faces, rays, locations = [np.zeros(0, np.int64)], [np.zeros(0, np.int64)], [np.zeros((0, 3))]
    last_hit = np.full(len(ray_origins), -1, dtype=np.int64)
    live = np.arange(len(ray_origins))
    for _ in range(max_hits):
        remaining = np.einsum("ij,ij->i", ends[live] - ray_origins[live], ray_directions[live])
        far = np.maximum(remaining * wrap.scale * (1 + 1e-5) + SLACK, 0.0).astype(np.float32)
        query = np.asarray(wrap.run(ray_origins[live], ray_directions[live], dists=far))
        hit = query != -1
        if not hit.any():
            break
        hit_rays, hit_tris = live[hit], query[hit].astype(np.int64)
        dupe = last_hit[hit_rays] == hit_tris
        last_hit[hit_rays] = hit_tris
        ok_rays, ok_tris, dupe_rays = hit_rays[~dupe], hit_tris[~dupe], hit_rays[dupe]
        new_origins, valid = trimesh.intersections.planes_lines(
            plane_origins=plane_origins[ok_tris], plane_normals=plane_normals[ok_tris],
            line_origins=ray_origins[ok_rays], line_directions=ray_directions[ok_rays])
        ok_rays, ok_tris = ok_rays[valid], ok_tris[valid]
        locations.append(new_origins)
        faces.append(ok_tris)
        rays.append(ok_rays)
        if not multiple_hits:
            break
        ray_origins[ok_rays] = new_origins + ray_offsets[ok_rays]
        ray_offsets[ok_rays] = ray_directions[ok_rays] * base_offset
        ray_offsets[dupe_rays] *= 2.0
        ray_origins[dupe_rays] += ray_offsets[dupe_rays]
        live = np.concatenate([ok_rays, dupe_rays])
    return np.concatenate(faces), np.concatenate(rays), np.concatenate(locations)
