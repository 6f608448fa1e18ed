"""Generate the demo cell (meshes) and the demo project in assets/demo/.

Run: ``python scripts/make_demo_cell.py``. Deterministic: the same files every run. The cell is a
table with a UR5 at the world origin, a steel fixture plate, and a wooden work-piece whose top
rises in a smooth hump, is crowned across its width, slightly irregular (0.1 mm, like planed wood) and has a seam groove along
its centre line. The demo path follows the seam: a line, a Nagata curve over the hump (three
points), a line, a circular arc turning off the seam, and a Nagata curve from surface normals.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import trimesh

from cadpath.cell import Cell, Part
from cadpath.path.orientation import quaternions_from_matrices, rotations_from_approach
from cadpath.project import Project, parse_project

OUT = Path(__file__).resolve().parents[1] / "assets" / "demo"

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
        "version": 1,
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
        "paths": [{"name": "seam", "frame": "wobj1", "segments": segments}],
    }
    parse_project(doc, "demo project")  # validate before writing
    (out / "project.json").write_text(json.dumps(doc, indent=2) + "\n")
    project = Project.open(out / "project.json")
    targets = project.targets("seam")
    print(f"wrote {out}: {len(targets)} targets on the seam")


if __name__ == "__main__":
    import sys

    main(Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
