"""The project document: cell parts, work frames, robot placement and paths, as versioned JSON."""

from cadpath.project.derive import Project, segment_from_doc, surface_oriented
from cadpath.project.document import (
    ProjectError,
    clean_temporary_files,
    dump_project,
    parse_project,
    read_project,
    resolve_mesh,
    save_project,
    write_atomic,
    write_files,
)
from cadpath.project.schema import FORMAT, VERSION, CellPartDoc, FrameDoc, PathDoc, ProjectDoc, RobotDoc, SegmentDoc

__all__ = [
    "FORMAT",
    "VERSION",
    "CellPartDoc",
    "FrameDoc",
    "PathDoc",
    "Project",
    "ProjectDoc",
    "ProjectError",
    "RobotDoc",
    "SegmentDoc",
    "clean_temporary_files",
    "dump_project",
    "parse_project",
    "read_project",
    "resolve_mesh",
    "save_project",
    "segment_from_doc",
    "surface_oriented",
    "write_atomic",
    "write_files",
]
