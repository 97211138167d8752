#!/usr/bin/env python3
"""Writes a deterministic office-like scene of about 10^5 triangles: an OBJ (with its MTL) and a scene file.

    python3 scripts/make-office.py [OUT_DIR]          (default: config/; writes meshes/office.obj,
                                                      meshes/office.mtl and office.toml there)

A 24 x 3 x 16 m open-plan office: rows of desks (top, legs, a monitor, a chair), partitions between the
rows, shelves full of books along the walls, and 16 emissive ceiling panels (MTL Ke). Every object is a
box, each face tessellated as a CAD export would (cells of at most CELL metres), so the file has about
10^5 triangles while the charts (docs/meshes.md) merge each face back into one element. The same OUT_DIR
always gets byte-identical files: no randomness but a fixed-seed generator, coordinates rounded to 0.1 mm.
The OBJ (about 4 MB) is not committed: config/office.toml is this script's output, and the test suite and
the benchmark regenerate the OBJ.
"""
import math
import os
import random
import sys

CELL = 0.25         # largest tessellation cell on objects, m
ROOM_CELL = 0.5     # on the room's floor, walls and ceiling
W, H, D = 24.0, 3.0, 16.0
LAMP_POWER = 150.0  # W per channel per ceiling panel

MATERIALS = {  # name: (Kd, Ke)
    "floor": ((0.35, 0.33, 0.30), None),
    "wall": ((0.75, 0.75, 0.72), None),
    "ceiling": ((0.85, 0.85, 0.85), None),
    "desk": ((0.60, 0.45, 0.30), None),
    "metal": ((0.55, 0.55, 0.58), None),
    "chair": ((0.15, 0.20, 0.45), None),
    "screen": ((0.05, 0.05, 0.06), None),
    "partition": ((0.45, 0.55, 0.50), None),
    "shelf": ((0.70, 0.68, 0.62), None),
    "book-red": ((0.60, 0.15, 0.12), None),
    "book-blue": ((0.15, 0.25, 0.55), None),
    "book-green": ((0.20, 0.45, 0.20), None),
    "book-cream": ((0.80, 0.75, 0.60), None),
}
LAMP_W, LAMP_D = 1.2, 0.6


def r(x):
    return round(x, 4) + 0.0  # + 0.0 turns -0.0 into 0.0


class Obj:
    def __init__(self):
        self.vertices = {}
        self.lines = []
        self.triangles = 0
        self.material = None

    def v(self, p):
        key = (r(p[0]), r(p[1]), r(p[2]))
        if key not in self.vertices:
            self.vertices[key] = len(self.vertices) + 1
            self.lines.append("v %r %r %r" % key)
        return self.vertices[key]

    def use(self, material):
        if material != self.material:
            self.lines.append("usemtl " + material)
            self.material = material

    def grid(self, o, u, v, cell):
        """The parallelogram o + s u + t v as a grid of quads (two triangles each), front cross(u, v)."""
        nu = max(1, math.ceil(math.hypot(*u) / cell - 1e-9))
        nv = max(1, math.ceil(math.hypot(*v) / cell - 1e-9))
        p = lambda i, j: [o[k] + u[k] * i / nu + v[k] * j / nv for k in range(3)]
        for j in range(nv):
            for i in range(nu):
                a, b, c, d = self.v(p(i, j)), self.v(p(i + 1, j)), self.v(p(i + 1, j + 1)), self.v(p(i, j + 1))
                self.lines.append("f %d %d %d\nf %d %d %d" % (a, b, c, a, c, d))
                self.triangles += 2

    def box(self, lo, hi, material, cell=CELL, omit=("bottom",)):
        """An axis-aligned box, faces outwards; faces resting on something are omitted."""
        self.use(material)
        dx, dy, dz = [hi[0] - lo[0], 0, 0], [0, hi[1] - lo[1], 0], [0, 0, hi[2] - lo[2]]
        faces = {
            "bottom": (lo, dx, dz), "top": ([lo[0], hi[1], lo[2]], dz, dx),
            "x-": (lo, dz, dy), "x+": ([hi[0], lo[1], lo[2]], dy, dz),
            "z-": (lo, dy, dx), "z+": ([lo[0], lo[1], hi[2]], dx, dy),
        }
        for name, (o, u, v) in faces.items():
            if name not in omit:
                self.grid(o, u, v, cell)


def desk(obj, x, z, facing):
    top_y = 0.75
    obj.box([x, top_y - 0.03, z], [x + 1.6, top_y, z + 0.8], "desk", omit=())
    for lx in (x + 0.05, x + 1.51):
        for lz in (z + 0.05, z + 0.71):
            obj.box([lx, 0, lz], [lx + 0.04, top_y - 0.03, lz + 0.04], "metal", omit=("bottom", "top"))
    # Monitor at the back edge: stand and screen.
    mz = z + (0.65 if facing > 0 else 0.1)
    obj.box([x + 0.75, top_y, mz], [x + 0.85, top_y + 0.15, mz + 0.05], "metal")
    obj.box([x + 0.5, top_y + 0.15, mz], [x + 1.1, top_y + 0.5, mz + 0.03], "screen")
    # Chair in front.
    cz = z - 0.55 if facing > 0 else z + 0.85
    obj.box([x + 0.78, 0, cz + 0.18], [x + 0.82, 0.42, cz + 0.22], "metal", omit=("bottom", "top"))
    obj.box([x + 0.55, 0.42, cz], [x + 1.05, 0.48, cz + 0.45], "chair", omit=())
    bz = cz if facing > 0 else cz + 0.4
    obj.box([x + 0.55, 0.48, bz], [x + 1.05, 1.0, bz + 0.05], "chair")
    for dx, dz in ((-0.25, 0), (0.25, 0), (0, -0.2), (0, 0.2)):
        obj.box([x + 0.78 + dx, 0, cz + 0.18 + dz], [x + 0.82 + dx, 0.03, cz + 0.22 + dz], "metal")


def shelf(obj, x, z, rng):
    """A 1.8 m wide, 0.35 m deep, 2.1 m tall shelf against the back wall (z = z), with books."""
    w, d, h = 1.8, 0.35, 2.1
    obj.box([x, 0, z], [x + 0.02, h, z + d], "shelf")
    obj.box([x + w - 0.02, 0, z], [x + w, h, z + d], "shelf")
    obj.box([x + 0.02, 0, z], [x + w - 0.02, h, z + 0.01], "shelf")
    books = [m for m in MATERIALS if m.startswith("book")]
    for level in range(5):
        y = 0.05 + level * 0.42
        obj.box([x + 0.02, y, z + 0.01], [x + w - 0.02, y + 0.02, z + d], "shelf", omit=())
        bx = x + 0.03
        while True:
            t = rng.choice((0.03, 0.04, 0.05, 0.06))
            if bx + t > x + w - 0.03:
                break
            bh = rng.choice((0.22, 0.25, 0.28, 0.31))
            obj.box([bx, y + 0.02, z + 0.02], [bx + t, y + 0.02 + bh, z + 0.02 + rng.choice((0.2, 0.24, 0.28))],
                    rng.choice(books))
            bx += t + 0.002


def office():
    rng = random.Random(20001)  # Mersenne Twister: the same sequence in every Python 3
    obj = Obj()
    obj.lines.append("# hmcrad office scene, written by scripts/make-office.py; do not edit")
    obj.lines.append("mtllib office.mtl")
    obj.lines.append("o office")
    # The room, fronts facing in.
    obj.use("floor")
    obj.grid([0, 0, 0], [0, 0, D], [W, 0, 0], ROOM_CELL)
    obj.use("ceiling")
    obj.grid([0, H, 0], [W, 0, 0], [0, 0, D], ROOM_CELL)
    obj.use("wall")
    obj.grid([0, 0, 0], [0, H, 0], [0, 0, D], ROOM_CELL)
    obj.grid([W, 0, 0], [0, 0, D], [0, H, 0], ROOM_CELL)
    obj.grid([0, 0, 0], [W, 0, 0], [0, H, 0], ROOM_CELL)
    obj.grid([0, 0, D], [0, H, 0], [W, 0, 0], ROOM_CELL)
    # Desks in 4 rows of 2 x 5, facing each other across a partition.
    for row in range(4):
        z0 = 3.0 + row * 3.2
        for col in range(10):
            x = 1.5 + col * 2.1
            desk(obj, x, z0, +1)
            desk(obj, x, z0 + 0.85, -1)
        obj.box([1.4, 0, z0 + 0.8], [1.4 + 10 * 2.1, 1.3, z0 + 0.85], "partition")
    # Shelves along the back wall (z = 0) and the front wall (z = D, rotated by mirroring in z).
    for i in range(12):
        shelf(obj, 0.6 + i * 1.9, 0.0, rng)
    # Ceiling panels, facing down, 1 cm below the ceiling: 4 x 4.
    obj.use("lamp")
    for i in range(4):
        for j in range(4):
            x, z = 2.4 + i * 6.0, 2.0 + j * 4.0
            obj.grid([x, H - 0.01, z], [LAMP_W, 0, 0], [0, 0, LAMP_D], 10.0)
    return obj


def mtl():
    lines = ["# hmcrad office scene materials, written by scripts/make-office.py; do not edit"]
    for name, (kd, _) in MATERIALS.items():
        lines += ["newmtl " + name, "Kd %r %r %r" % kd, ""]
    exitance = LAMP_POWER / (LAMP_W * LAMP_D)
    lines += ["newmtl lamp", "Kd 0 0 0", "Ke %r %r %r" % (exitance, exitance, exitance)]
    return "\n".join(lines) + "\n"


SCENE = """# office: a 24 x 3 x 16 m open-plan office of about 10^5 triangles (desks, chairs, monitors,
# partitions, shelves of books, 16 ceiling panels), written by scripts/make-office.py with meshes/office.obj
# and meshes/office.mtl (not committed: run the script to make them; it rewrites this file identically).
# The charts merge each box face's tessellation back into one element (docs/meshes.md).

[run]
photons = 10_000_000
seed = 1

[[mesh]]
name = "office"
file = "meshes/office.obj"      # the lamps are its emissive faces (Ke in office.mtl), {power:g} W each

[camera]
eye = [1.0, 1.7, 15.5]
look_at = [12.0, 0.8, 4.0]
up = [0, 1, 0]
vfov = 70
width = 640
height = 480
"""


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "config")
    os.makedirs(os.path.join(out, "meshes"), exist_ok=True)
    obj = office()
    with open(os.path.join(out, "meshes", "office.obj"), "w") as f:
        f.write("\n".join(obj.lines) + "\n")
    with open(os.path.join(out, "meshes", "office.mtl"), "w") as f:
        f.write(mtl())
    with open(os.path.join(out, "office.toml"), "w") as f:
        f.write(SCENE.format(power=LAMP_POWER))
    print("make-office: %d triangles, %d vertices in %s" % (obj.triangles, len(obj.vertices), os.path.join(out, "meshes", "office.obj")))


if __name__ == "__main__":
    main()
