"""Cell meshes: loading (trimesh), units, placement, ray picking and surface normal queries."""

from cadpath.cell.cell import Cell, Part, PickHit
from cadpath.cell.meshes import MESH_FORMATS, STEP_FORMATS, UNITS, CellError, load_mesh

__all__ = ["MESH_FORMATS", "STEP_FORMATS", "UNITS", "Cell", "CellError", "Part", "PickHit", "load_mesh"]
