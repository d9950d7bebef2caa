#!/usr/bin/env python3
"""Writes splines_2000.json: 125 NURBS tori (16 rational Bezier patches each, 2000 in all) on a
5 x 5 x 5 lattice, turned every which way, each traced directly as spline surfaces. The upper end
of the paper's spline models (Figure 14: 20 to 2000 patches). Deterministic:
    python3 scenes/make_splines_2000.py"""
import json
import math
import pathlib

HERE = pathlib.Path(__file__).resolve().parent
N = 5


def main():
    materials = {"floor": {"type": "diffuse", "color": [0.42, 0.42, 0.45]}}
    palette = [[0.8, 0.3, 0.2], [0.85, 0.65, 0.2], [0.3, 0.6, 0.35], [0.25, 0.45, 0.8], [0.6, 0.35, 0.7]]
    for i, c in enumerate(palette):
        materials[f"c{i}"] = {"type": "polished", "color": c, "ior": 1.5, "phong_exponent": 80}
    objects = [{"type": "plane", "point": [0, -0.05, 0], "normal": [0, 1, 0], "size": 60, "material": "floor"}]
    for k in range(N ** 3):
        x, y, z = k % N, (k // N) % N, k // (N * N)
        # A torus around y, then turned about a tilted axis by an angle of its own.
        angle = (37 * k) % 180
        axis = [math.cos(k * 0.9), 0.6, math.sin(k * 0.9)]
        objects.append({"type": "nurbs",
                        "generate": {"shape": "torus", "center": [0, 0, 0], "major_radius": 0.32, "minor_radius": 0.11},
                        "transform": {"rotate": {"axis": axis, "degrees": angle},
                                      "translate": [(x - 2) * 1.0, 0.5 + y * 1.0, (z - 2) * 1.0]},
                        "material": f"c{(x + y + z) % len(palette)}"})
    scene = {
        "name": "splines_2000",
        "camera": {"eye": [6.5, 5.6, 7.6], "look_at": [0, 2.4, 0], "up": [0, 1, 0], "fov": 40},
        "render": {"width": 512, "height": 512, "max_depth": 3},
        "ambient": {"type": "hemispheres", "a": [0.4, 0.45, 0.55], "b": [0.18, 0.16, 0.14], "axis": [0, 1, 0]},
        "background": "ambient",
        "lights": [{"type": "point", "position": [-6, 12, 8], "color": [0.95, 0.92, 0.85]}],
        "materials": materials,
        "objects": objects,
    }
    (HERE / "splines_2000.json").write_text(json.dumps(scene, indent=1) + "\n")


if __name__ == "__main__":
    main()
