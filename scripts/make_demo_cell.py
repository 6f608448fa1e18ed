"""Generate the demo cell (meshes) and the demo project in assets/demo/.

Run: ``python scripts/make_demo_cell.py``. Deterministic: the same files every run. The cell is a
table with a UR5 at the world origin, a steel fixture plate, and a wooden work-piece whose top
rises in a smooth hump, is crowned across its width, slightly irregular (0.1 mm, like planed wood) and has a seam groove along
its centre line. The demo path follows the seam: a line, a Nagata curve over the hump (three
points), a line, a circular arc turning off the seam, and a Nagata curve from surface normals.

Beside it lies a STEP part made here with OpenCascade (a 10 mm plate with a filleted corner, a
through hole and a free-form B-spline side), and a second path follows the exact edges of its top
face all round: lines, the fillet's arc and the B-spline.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import trimesh

from cadpath.cell import Cell, Part
from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.project import Project, parse_project

OUT = Path(__file__).resolve().parents[1] / "assets" / "demo"

# the STEP plate, in millimetres in its own frame: bottom at z = 0
PLATE_MM = (180.0, 110.0, 10.0)
PLATE_FILLET_MM = 12.0
PLATE_HOLE_MM = (130.0, 55.0, 12.5)  # centre x, y and radius
PLATE_WAVE_MM = [(0.0, 0.0), (45.0, -6.0), (90.0, 3.0), (135.0, -5.0), (180.0, 0.0)]  # the side y = 0
PLATE_ORIGIN = np.array([0.12, 0.17, 0.0])  # on the table, beside the fixture [m]

# work-piece, in its own frame: x 0..0.32 m along the seam, y -0.10..0.10, bottom at z = 0
LENGTH, WIDTH, BASE_HEIGHT = 0.32, 0.20, 0.04
HUMP_START, HUMP_END, HUMP_HEIGHT = 0.06, 0.24, 0.02
GROOVE_HALF_WIDTH, GROOVE_DEPTH = 0.005, 0.0003
ROUGHNESS = 0.0001
CROWN = 0.005  # the top falls by this much from the centre line to the long edges [m]
PIECE_ORIGIN = np.array([0.30, -0.02, 0.015])  # on the fixture plate
TCP_LENGTH = 0.12


def top_height(x: np.ndarray, y: np.ndarray, rng_phases: np.ndarray) -> np.ndarray:
    """Top surface z(x, y) of the work-piece in its own frame [m]."""
    t = np.clip((x - HUMP_START) / (HUMP_END - HUMP_START), 0.0, 1.0)
    hump = HUMP_HEIGHT * 0.5 * (1.0 - np.cos(2.0 * np.pi * t))
    rough = np.zeros_like(x)
    for k, (px, py, wx, wy) in enumerate(rng_phases):
        rough += np.sin(2 * np.pi * x / wx + px) * np.sin(2 * np.pi * y / wy + py) / (k + 1)
    rough *= ROUGHNESS / np.sum(1.0 / (np.arange(len(rng_phases)) + 1))
    groove = -GROOVE_DEPTH * np.clip(1.0 - (y / GROOVE_HALF_WIDTH) ** 2, 0.0, 1.0) ** 2  # a smooth, shallow seam
    crown = -CROWN * (y / (WIDTH / 2)) ** 2
    return BASE_HEIGHT + hump + crown + rough + groove


def heightfield_block(xs: np.ndarray, ys: np.ndarray, z: np.ndarray) -> trimesh.Trimesh:
    """A closed block: the top z[i, j] over the grid xs x ys, flat bottom at 0, vertical sides."""
    nx, ny = len(xs), len(ys)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    top = np.column_stack([gx.ravel(), gy.ravel(), z.ravel()])
    bottom = np.column_stack([gx.ravel(), gy.ravel(), np.zeros(nx * ny)])
    verts = np.vstack([top, bottom])
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = [np.column_stack([a, b, c]), np.column_stack([a, c, d])]  # top, facing +z
    off = nx * ny
    faces += [np.column_stack([a + off, c + off, b + off]), np.column_stack([a + off, d + off, c + off])]
    ring = np.concatenate([idx[:, 0], idx[-1, 1:], idx[-2::-1, -1], idx[0, -2:0:-1]])  # counter-clockwise
    nxt = np.roll(ring, -1)
    faces += [np.column_stack([ring, ring + off, nxt]), np.column_stack([nxt, ring + off, nxt + off])]
    mesh = trimesh.Trimesh(verts, np.vstack(faces), process=True)
    mesh.fix_normals()
    return mesh


def build_meshes() -> dict[str, trimesh.Trimesh]:
    rng = np.random.default_rng(20240611)
    phases = np.column_stack(
        [
            rng.uniform(0, 2 * np.pi, 6),
            rng.uniform(0, 2 * np.pi, 6),
            rng.uniform(0.04, 0.08, 6),
            rng.uniform(0.04, 0.08, 6),
        ]
    )
    xs = np.linspace(0.0, LENGTH, 81)  # 4 mm: finer than the surface's features, light to query and draw
    ys = np.unique(
        np.round(
            np.concatenate(
                [np.linspace(-WIDTH / 2, WIDTH / 2, 51), np.linspace(-GROOVE_HALF_WIDTH, GROOVE_HALF_WIDTH, 11)]
            ),
            9,
        )
    )
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    piece = heightfield_block(xs, ys, top_height(gx, gy, phases))
    table = trimesh.creation.box(extents=[1200.0, 800.0, 40.0])  # in millimetres, placed by its pose
    fixture = trimesh.creation.box(extents=[0.40, 0.28, 0.015])
    fixture.apply_translation([0.0, 0.0, 0.0075])
    stop = trimesh.creation.box(extents=[0.02, 0.22, 0.03])
    stop.apply_translation([-0.01 - LENGTH / 2 - 0.001, 0.0, 0.015 + 0.015])
    fixture = trimesh.util.concatenate([fixture, stop])
    return {"table": table, "fixture": fixture, "workpiece": piece}


def make_plate(path: Path) -> None:
    """Write the demo's STEP plate (millimetres) with OpenCascade."""
    from OCP.BRepAlgoAPI import BRepAlgoAPI_Cut
    from OCP.BRepBuilderAPI import BRepBuilderAPI_MakeEdge, BRepBuilderAPI_MakeFace, BRepBuilderAPI_MakeWire
    from OCP.BRepFilletAPI import BRepFilletAPI_MakeFillet
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeCylinder, BRepPrimAPI_MakePrism
    from OCP.GeomAPI import GeomAPI_PointsToBSpline
    from OCP.gp import gp_Ax2, gp_Dir, gp_Pnt, gp_Vec
    from OCP.OCP.collections import Array1_gp_Pnt
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer
    from OCP.TopAbs import TopAbs_EDGE
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    lx, ly, lz = PLATE_MM
    wave = Array1_gp_Pnt(1, len(PLATE_WAVE_MM))
    for i, (x, y) in enumerate(PLATE_WAVE_MM, start=1):
        wave.SetValue(i, gp_Pnt(x, y, 0.0))
    outline = BRepBuilderAPI_MakeWire()
    outline.Add(BRepBuilderAPI_MakeEdge(GeomAPI_PointsToBSpline(wave).Curve()).Edge())
    corners = [(lx, 0.0), (lx, ly), (0.0, ly), (0.0, 0.0)]
    for a, b in itertools.pairwise(corners):
        outline.Add(BRepBuilderAPI_MakeEdge(gp_Pnt(*a, 0.0), gp_Pnt(*b, 0.0)).Edge())
    body = BRepPrimAPI_MakePrism(BRepBuilderAPI_MakeFace(outline.Wire()).Face(), gp_Vec(0.0, 0.0, lz)).Shape()
    hx, hy, hr = PLATE_HOLE_MM
    body = BRepAlgoAPI_Cut(
        body, BRepPrimAPI_MakeCylinder(gp_Ax2(gp_Pnt(hx, hy, -1.0), gp_Dir(0, 0, 1)), hr, lz + 2).Shape()
    ).Shape()
    fillet = BRepFilletAPI_MakeFillet(body)
    edges = TopExp_Explorer(body, TopAbs_EDGE)
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    while edges.More():  # round the vertical edge at the corner (lx, ly)
        edge = TopoDS.Edge(edges.Current())
        props = GProp_GProps()
        BRepGProp.LinearProperties_s(edge, props)
        c = props.CentreOfMass()
        if abs(c.X() - lx) < 1e-6 and abs(c.Y() - ly) < 1e-6:
            fillet.Add(PLATE_FILLET_MM, edge)
        edges.Next()
    from OCP.Interface import Interface_Static

    writer = STEPControl_Writer()
    Interface_Static.SetCVal_s("xstep.cascade.unit", "MM")  # the shape is built in millimetres
    writer.Transfer(fillet.Shape(), STEPControl_AsIs)
    writer.Write(str(path))
    # the header's time stamp would change the file at every run: fix it
    import re

    text = path.read_text()
    path.write_text(re.sub(r"FILE_NAME\('([^']*)','[^']*'", r"FILE_NAME('\1','2026-01-01T00:00:00'", text, count=1))


def top_face_edges(step: Path) -> tuple[int, list[int], list[bool]]:
    """The plate's top face, the edges of its outer boundary in order and which run reversed."""
    from cadpath.cad import face_boundary, read_step
    from cadpath.cad.edges import chain_directions

    part = read_step(step)
    top = max(
        (f for f in part.faces if f.kind == "plane"),
        key=lambda f: float(np.mean(part.mesh.triangles_center[part.face_of_triangle == f.index][:, 2])),
    )
    edges = face_boundary(part, top.index)
    return top.index, edges, chain_directions(part, edges)


def pose(translation: np.ndarray | list[float]) -> list[list[float]]:
    t = np.eye(4)
    t[:3, 3] = translation
    return t.tolist()


def main(out: Path = OUT) -> None:
    meshes = build_meshes()
    mesh_dir = out / "meshes"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    meshes["table"].export(mesh_dir / "table.stl")
    meshes["fixture"].export(mesh_dir / "fixture.glb")
    meshes["workpiece"].export(mesh_dir / "workpiece.stl")
    make_plate(mesh_dir / "plate.step")
    top, plate_edges, plate_reversed = top_face_edges(mesh_dir / "plate.step")

    fixture_centre = PIECE_ORIGIN + np.array([LENGTH / 2, 0.0, -0.015])
    poses = {"table": pose([0.30, 0.0, -0.02]), "fixture": pose(fixture_centre), "workpiece": pose(PIECE_ORIGIN)}
    cell = Cell(
        [
            Part("table", meshes["table"].copy().apply_scale(1e-3), np.array(poses["table"])),
            Part("fixture", meshes["fixture"], np.array(poses["fixture"])),
            Part("workpiece", meshes["workpiece"], np.array(poses["workpiece"])),
        ]
    )

    def on_seam(x_local: float, y_local: float = 0.0) -> list[float]:
        """The surface point above (x, y) of the work-piece, in the world [m]."""
        hit = cell.pick(PIECE_ORIGIN + np.array([x_local, y_local, 0.5]), [0.0, 0.0, -1.0])
        assert hit is not None and hit.part == "workpiece"
        return [round(float(v), 6) for v in hit.point]

    def normal_at(p: list[float]) -> list[float]:
        n = cell.surface_normals(np.array([p]))[0]
        return [round(float(v), 6) for v in n / np.linalg.norm(n)]

    down = [0.0, 1.0, 0.0, 0.0]

    def tilted(deg: float) -> list[float]:
        rot = rotations_from_approach(
            np.array([[np.sin(np.radians(deg)), 0.0, -np.cos(np.radians(deg))]]), np.array([[1.0, 0.0, 0.0]])
        )
        return [round(float(v), 9) for v in quaternions_from_matrices(rot)[0]]

    p0, p1 = on_seam(0.012), on_seam(HUMP_START)
    hump_mid, p2 = on_seam((HUMP_START + HUMP_END) / 2), on_seam(HUMP_END)
    p3 = on_seam(0.28)
    r = 0.025
    centre = np.array([0.28, r])
    arc_mid = on_seam(*(centre + r * np.array([np.sin(np.pi / 4), -np.cos(np.pi / 4)])))
    p4 = on_seam(0.28 + r, r)
    p5 = on_seam(0.28 + r, 0.085)
    segments = [
        {"kind": "linear", "points": [p0, p1], "step": 0.005, "orientations": [tilted(-10.0), down]},
        {"kind": "nagata", "points": [p1, hump_mid, p2], "step": 0.005, "orientation": "surface"},
        {"kind": "linear", "points": [p2, p3], "step": 0.005, "orientations": [down]},
        {"kind": "arc", "points": [p3, arc_mid, p4], "step": 0.004, "orientations": [down, tilted(8.0), down]},
        {
            "kind": "nagata",
            "points": [p4, p5],
            "normals": [normal_at(p4), normal_at(p5)],
            "step": 0.005,
            "spacing": "uniform",
            "orientation": "surface",
        },
    ]
    corner = PIECE_ORIGIN + np.array([0.0, -WIDTH / 2, BASE_HEIGHT])
    doc = {
        "format": "cadpath-project",
        "version": 3,
        "cell": [
            {
                "name": "table",
                "mesh": "meshes/table.stl",
                "units": "mm",
                "pose": poses["table"],
                "color": [150, 150, 155],
            },
            {
                "name": "fixture",
                "mesh": "meshes/fixture.glb",
                "units": "m",
                "pose": poses["fixture"],
                "color": [90, 100, 120],
            },
            {
                "name": "workpiece",
                "mesh": "meshes/workpiece.stl",
                "units": "m",
                "pose": poses["workpiece"],
                "color": [196, 150, 96],
            },
            {
                "name": "plate",
                "mesh": "meshes/plate.step",
                "units": "mm",
                "pose": pose(PLATE_ORIGIN),
                "color": [120, 160, 190],
            },
        ],
        "frames": [
            {
                "name": "wobj1",
                "points": [
                    [round(float(v), 6) for v in corner],
                    [round(float(v), 6) for v in corner + np.array([LENGTH, 0.0, 0.0])],
                    [round(float(v), 6) for v in corner + np.array([0.0, WIDTH, 0.0])],
                ],
            }
        ],
        "robot": {"model": "ur5", "base": np.eye(4).tolist(), "tcp": pose([0.0, 0.0, TCP_LENGTH])},
        "paths": [
            {"name": "seam", "frame": "wobj1", "segments": segments},
            {
                "name": "plate_edge",
                "segments": [
                    {
                        "kind": "edge",
                        "part": "plate",
                        "edge": e,
                        "face": top,
                        "reverse": r,
                        "step": 0.005,
                        "tolerance": 1e-4,
                    }
                    for e, r in zip(plate_edges, plate_reversed, strict=True)
                ],
            },
        ],
    }
    parse_project(doc, "demo project")  # validate before writing
    (out / "project.json").write_text(json.dumps(doc, indent=2) + "\n")
    project = Project.open(out / "project.json")
    targets = project.targets("seam")
    edge = project.targets("plate_edge")
    print(f"wrote {out}: {len(targets)} targets on the seam, {len(edge)} round the plate's top face")


if __name__ == "__main__":
    import sys

    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
