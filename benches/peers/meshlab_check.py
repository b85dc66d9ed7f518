"""An independent printability check of a mesh file with PyMeshLab (MeshLab's own filters, none of
futurist's code): merges the file's coincident corners (an STL repeats them), then prints one JSON
line with MeshLab's topological measures (boundary edges, non-2-manifold edges and vertices,
connected components, genus), its volume (positive when the faces point outward) and the faces
MeshLab's self-intersection filter selects. Exits 1 when the mesh is not closed, not 2-manifold,
has a self-intersecting face or a volume that is not positive; 2 on a usage or read error.

usage: python3 benches/peers/meshlab_check.py MESH.stl
install (PyMeshLab wheels, ~100 MB):
    python3 -m venv /tmp/pml && /tmp/pml/bin/pip install pymeshlab
Compare its line with `futurist check MESH.stl` (bodies, volume, crossings): docs/performance.md's
print-resolution section says which outputs were checked both ways.
"""
import json
import sys
import time

try:
    import pymeshlab
except ImportError:
    sys.exit("meshlab_check.py: pymeshlab does not import (see this file's header to install it)")

if len(sys.argv) != 2:
    print(__doc__, file=sys.stderr)
    sys.exit(2)
t0 = time.time()
ms = pymeshlab.MeshSet()
try:
    ms.load_new_mesh(sys.argv[1])
except pymeshlab.PyMeshLabException as e:
    sys.exit(f"meshlab_check.py: cannot read {sys.argv[1]}: {e}")
ms.meshing_merge_close_vertices(threshold=pymeshlab.PercentageValue(0.0))
topo = ms.get_topological_measures()
volume = ms.get_geometric_measures().get("mesh_volume")
ms.compute_selection_by_self_intersections_per_face()
keys = ["vertices_number", "faces_number", "boundary_edges", "non_two_manifold_edges",
        "non_two_manifold_vertices", "connected_components_number", "genus"]
out = {k: topo.get(k) for k in keys}
out["volume"] = volume
out["self_intersecting_faces"] = ms.current_mesh().selected_face_number()
out["seconds"] = round(time.time() - t0, 1)
print(json.dumps(out))
sound = (out["boundary_edges"] == 0 and out["non_two_manifold_edges"] == 0
         and out["non_two_manifold_vertices"] == 0 and out["self_intersecting_faces"] == 0
         and volume is not None and volume > 0)
sys.exit(0 if sound else 1)
