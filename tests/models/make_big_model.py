"""A model of about a million triangles with its materials, for the loading figures of
docs/models.md: a wavy sheet of N x N quads (two triangles each, with normals and UVs), its
two halves in two materials of an MTL, written as OBJ; and the same mesh as a scene file's
plain `mesh` (one material) beside it, to compare with.

    python3 tests/models/make_big_model.py OUT_FOLDER [N]     (N = 708: 1,002,528 triangles)
"""
import json
import math
import pathlib
import sys


def main():
    out = pathlib.Path(sys.argv[1])
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 708
    out.mkdir(parents=True, exist_ok=True)
    lines = ["mtllib sheet.mtl"]
    for j in range(n + 1):
        for i in range(n + 1):
            x, z = i / n * 2 - 1, j / n * 2 - 1
            y = 0.05 * math.sin(9 * x) * math.cos(7 * z)
            lines.append(f"v {x:.6f} {y:.6f} {z:.6f}")
    for j in range(n + 1):
        for i in range(n + 1):
            lines.append(f"vt {i / n:.6f} {j / n:.6f}")
    for j in range(n + 1):
        for i in range(n + 1):
            x, z = i / n * 2 - 1, j / n * 2 - 1
            dx, dz = 0.45 * math.cos(9 * x) * math.cos(7 * z), -0.35 * math.sin(9 * x) * math.sin(7 * z)
            length = math.sqrt(dx * dx + 1 + dz * dz)
            lines.append(f"vn {-dx / length:.6f} {1 / length:.6f} {-dz / length:.6f}")
    for half, material in ((0, "left"), (1, "right")):
        lines.append(f"usemtl {material}")
        for j in range(n):
            for i in range(half * n // 2, (half + 1) * n // 2 if half == 0 else n):
                a = j * (n + 1) + i + 1
                b, c, d = a + 1, a + n + 2, a + n + 1
                lines.append(f"f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}")
                lines.append(f"f {a}/{a}/{a} {c}/{c}/{c} {d}/{d}/{d}")
    (out / "sheet.obj").write_text("\n".join(lines) + "\n")
    (out / "sheet.mtl").write_text("newmtl left\nKd 0.7 0.2 0.2\nillum 2\nnewmtl right\nKd 0.2 0.3 0.7\nKs 0.4 0.4 0.4\n"
                                   "Ns 60\nillum 2\n")
    (out / "plain.json").write_text(json.dumps({
        "camera": {"eye": [0, 2, 3], "look_at": [0, 0, 0]}, "materials": {"m": {"type": "diffuse"}},
        "lights": [{"type": "point", "position": [0, 5, 0]}],
        "objects": [{"type": "mesh", "file": "sheet.obj", "material": "m"}]}))
    print(f"{out / 'sheet.obj'}: {2 * n * n} triangles")


if __name__ == "__main__":
    main()
