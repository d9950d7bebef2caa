#pragma once
// Procedural triangle meshes, so scenes (and benchmarks) can have heavy, exactly reproducible
// geometry without shipping mesh files.

#include "scene/triangle_mesh.h"

namespace frameless {

struct TorusKnotRecipe {
  int p = 2, q = 3;           // winds p times around the axis, q times through the hole
  float radius = 1.0f;        // of the knot's centre line
  float tube_radius = 0.25f;
  int segments = 600;         // along the knot
  int sides = 80;             // around the tube
};

// A closed tube along a (p, q) torus knot with smooth vertex normals: 2 * segments * sides
// triangles, counter-clockwise seen from outside.
TriangleMesh make_torus_knot(const TorusKnotRecipe& recipe);

}  // namespace frameless
