#pragma once
// A model (formats/model_file.h) in a scene being built: each part a triangle mesh with its
// material (the table of formats/model_materials.h, or a scene material that overrides it by
// name), its textures decoded and charged to the scene's budget (a missing or unreadable one is
// a note and the material's flat colour), its emitters and punctual lights as the scene's lights.

#include <glm/mat4x4.hpp>
#include <map>
#include <string>
#include <vector>

#include "formats/model_file.h"
#include "scene/scene.h"
#include "scene/scene_budget.h"
#include "util/user_error.h"

namespace frameless {

struct ModelPlacement {
  glm::mat4 transform{1.0f};
  // A model material's name -> the scene material that replaces it.
  std::map<std::string, uint32_t> material_overrides;
};

struct PlacedModel {
  std::vector<ModelCamera> cameras;  // the file's, placed
  std::vector<Light> lights;         // its emitters' and its punctual lights, placed
  Bounds bounds;                     // of its triangles, placed
};

// Adds the model's parts, materials and textures to the builder's scene (notes go to its
// Scene::notes) and returns what the caller places: cameras and lights. Throws UserError at
// `where` when the textures would exceed the budget.
PlacedModel add_model(SceneBuilder& builder, SceneBudget& budget, const Model& model, const ModelPlacement& placement,
                      const InputLocation& where);

// The renderer's lights for a model's punctual ones and its emitters, in its placement: an
// emitter's colour is its emission over the brightest emitter's largest channel (the lights
// have no falloff: the file's scale, which sets a path tracer's exposure, keeps only relative
// brightness), a punctual light's colour its hue (largest channel 1); a spot is a point light,
// a directional light a point light 100 scene diagonals away. Notes say what was approximated.
std::vector<Light> lights_of_model(const Model& model, const ModelPlacement& placement, const Bounds& bounds,
                                   std::vector<std::string>& notes);

// A camera that frames the bounds as the viewers' fit does: the bounding sphere in a 45-degree
// view, looking down -z (glTF's forward).
CameraSpec framing_camera(const Bounds& bounds);

}  // namespace frameless
