#include "formats/scene_file.h"

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_transform.hpp>
#include <glm/mat4x4.hpp>
#include <algorithm>
#include <map>

#include "scene/bezier_patch.h"
#include "formats/bpt_file.h"
#include "formats/mesh_file.h"
#include "formats/model_file.h"
#include "formats/model_scene.h"
#include "scene/nurbs.h"
#include "scene/mesh_generators.h"
#include "image/image.h"
#include "scene/crack_spheres.h"
#include "scene/isosurface.h"
#include "scene/scalar_volume.h"
#include "scene/sphere_order.h"
#include "scene/sphere_set.h"
#include "scene/scene_budget.h"
#include "util/input_file.h"
#include "util/json_reader.h"
#include "util/orthonormal_basis.h"

namespace frameless {
namespace {

using shading::Ambient;
using shading::Material;

constexpr double kMaxCoordinate = 1e7;  // beyond this, float hit points lose the precision we need

glm::vec3 position(const JsonReader& r) {
  glm::vec3 p = r.vec3();
  for (int i = 0; i < 3; ++i)
    if (std::abs(p[i]) > kMaxCoordinate) r[size_t(i)].fail(fmt::format("coordinate beyond +-{:g}", kMaxCoordinate));
  return p;
}

glm::vec3 direction(const JsonReader& r) {
  glm::vec3 d = position(r);
  if (!(glm::length(d) > 1e-12f)) r.fail("must not be the zero vector");
  return glm::normalize(d);
}

// The part of a document that is being turned into a scene, with what it has read so far.
class Loader {
 public:
  Loader(const nlohmann::json& doc, std::string name, std::filesystem::path base)
      : root_(doc, name), name_(std::move(name)), base_(std::move(base)) {}

  Scene load() {
    root_.expect_keys({"name", "camera", "render", "shadows", "ambient", "background", "lights", "textures",
                       "materials", "objects"});
    Scene& s = builder_.scene();
    s.name = root_.has("name") ? root_.at("name").string() : std::filesystem::path(name_).stem().string();
    // A camera given in full is read now; one that names a model's camera (or none, with a
    // model) once the models are in.
    const std::optional<JsonReader> camera = root_.find("camera");
    const bool camera_given = camera && camera->raw().is_object();
    // Without a model, a scene needs its camera in full: said before anything else is read.
    const nlohmann::json& objects_raw = root_.raw().contains("objects") ? root_.raw()["objects"] : nlohmann::json();
    const bool has_models = objects_raw.is_array() && std::ranges::any_of(objects_raw, [](const nlohmann::json& o) {
      return o.is_object() && o.contains("type") && o["type"] == "model";
    });
    if (!has_models) s.camera = read_camera(root_.at("camera"));
    else if (camera_given) s.camera = read_camera(*camera);
    if (auto r = root_.find("render")) s.settings = read_render(*r);
    if (auto sh = root_.find("shadows")) s.shadows = read_shadows(*sh);
    if (auto a = root_.find("ambient")) s.ambient = read_ambient(*a);
    if (auto b = root_.find("background")) s.background = read_background(*b);
    if (auto l = root_.find("lights")) {
      if (l->size() > kMaxLights) l->fail(fmt::format("{} lights: at most {}", l->size(), kMaxLights));
      for (size_t i = 0; i < l->size(); ++i) s.lights.push_back(read_light((*l)[i]));
    }
    if (auto t = root_.find("textures")) read_textures(*t);
    if (auto m = root_.find("materials")) read_materials(*m);
    JsonReader objects = root_.at("objects");
    if (objects.size() == 0) objects.fail("the scene has no objects");
    for (size_t i = 0; i < objects.size(); ++i) read_object(objects[i]);
    if (has_models && !camera_given) s.camera = model_camera(camera);
    for (const ModelCamera& c : model_cameras_) s.viewpoints.push_back({c.name, c.spec});
    light_models(s);
    charge_penumbra(s);
    return builder_.finish();
  }

  // The scene's camera when the document gives none in full: the models' camera it names (by
  // index or name), else their first, else one that frames the scene as the viewers' fit does.
  CameraSpec model_camera(const std::optional<JsonReader>& named) {
    if (named) {
      std::string known;
      for (size_t i = 0; i < model_cameras_.size(); ++i)
        known += fmt::format("{}{} \"{}\"", i ? ", " : "", i, model_cameras_[i].name);
      if (known.empty()) known = "none";
      if (named->raw().is_number_integer()) {
        const int64_t i = named->integer();
        if (i < 0 || size_t(i) >= model_cameras_.size())
          named->fail(fmt::format("no model camera {} (the models' cameras: {})", i, known));
        return model_cameras_[size_t(i)].spec;
      }
      if (!named->raw().is_string()) named->fail("expected a camera, or a model camera's index or name");
      const std::string name = named->string();
      for (const ModelCamera& c : model_cameras_)
        if (c.name == name) return c.spec;
      named->fail(fmt::format("no model camera \"{}\" (the models' cameras: {})", name, known));
    }
    if (!model_cameras_.empty()) return model_cameras_.front().spec;
    return framing_camera(builder_.scene().bounds());
  }

  // The models' lights join the document's; a scene with models and no light at all gets a
  // default one above the camera, and says so.
  void light_models(Scene& s) {
    if (!models_placed_) return;
    for (Light& l : model_lights_) {
      if (s.lights.size() >= kMaxLights) {
        s.notes.push_back(fmt::format("more than {} lights: the models' last ones are left out", kMaxLights));
        break;
      }
      s.lights.push_back(std::move(l));
    }
    if (!s.lights.empty()) return;
    const Bounds& b = s.bounds();
    Light light;
    light.position = s.camera.eye + 0.25f * std::max(b.diagonal(), 1e-3f) * glm::normalize(s.camera.up);
    s.lights.push_back(light);
    s.notes.push_back("the model has no lights: a default white point light above the camera");
  }

  void read_model(const JsonReader& r) {
    r.expect_keys({"type", "file", "transform", "materials"});
    JsonReader file = r.at("file");
    // A model file given as the scene itself: its problems are the file's, not a JSON path's.
    const InputLocation where = whole_model_ ? InputLocation{name_, ""} : file.location();
    const std::string path = (base_ / file.string()).string();
    Model model = whole_model_ ? load_model_file(path, name_, "") : load_model_file(path, name_, file.path());
    ModelPlacement placement;
    if (auto t = r.find("transform")) placement.transform = read_transform(*t);
    if (auto overrides = r.find("materials")) {
      overrides->expect_object();
      for (const auto& [name, unused] : overrides->raw().items()) {
        // The materials the model's parts wear (Assimp adds a default one that none may).
        auto worn = [&](size_t i) {
          return std::ranges::any_of(model.parts, [&](const ModelPart& p) { return p.material == i; });
        };
        bool known = false;
        std::string names;
        for (size_t i = 0; i < model.materials.size(); ++i) {
          if (!worn(i)) continue;
          known |= model.materials[i].name == name;
          names += (names.empty() ? "\"" : ", \"") + model.materials[i].name + "\"";
        }
        if (!known) {
          overrides->at(name).fail(fmt::format("the model has no material \"{}\" (its materials: {})", name, names));
        }
        placement.material_overrides[name] = id_of(overrides->at(name), material_ids_, "material");
      }
    }
    PlacedModel placed = add_model(builder_, budget_, model, placement, where);
    for (ModelCamera& c : placed.cameras) model_cameras_.push_back(std::move(c));
    for (Light& l : placed.lights) model_lights_.push_back(std::move(l));
    models_placed_ = true;
  }

 private:
  // Each soft light of the approximate method builds its own levels of boxes over every
  // occluder: charged before finish() builds them.
  void charge_penumbra(const Scene& s) {
    if (s.shadows.method != ShadowMethod::approximate) return;
    const uint64_t soft = uint64_t(std::ranges::count_if(s.lights, [](const Light& l) { return l.radius > 0.0f; }));
    const InputLocation where = root_.has("shadows") ? root_.at("shadows").location() : root_.location();
    auto charge = [&](size_t occluders, size_t bytes_each, const char* kind) {
      budget_.charge(soft * occluders, bytes_each, where,
                     fmt::format("approximate soft shadows of {} {} toward {} soft light{}", occluders, kind, soft,
                                 soft == 1 ? "" : "s"));
    };
    charge(builder_.penumbra_spheres(), SceneBudget::kBytesPerPenumbraSphere, "spheres");
    charge(builder_.penumbra_triangles(), SceneBudget::kBytesPerPenumbraTriangle, "triangles");
  }

  CameraSpec read_camera(const JsonReader& r) {
    r.expect_keys({"eye", "look_at", "up", "fov"});
    CameraSpec c;
    c.eye = position(r.at("eye"));
    c.look_at = position(r.at("look_at"));
    if (auto up = r.find("up")) c.up = up->vec3();
    if (auto fov = r.find("fov")) c.fov_degrees = float(fov->number_in(0, 180, true, true));
    if (auto problem = find_camera_problem(c)) {
      if (r.has(problem->field)) r.at(problem->field).fail(problem->problem);
      r.fail(problem->field + " " + problem->problem);
    }
    return c;
  }

  RenderSettings read_render(const JsonReader& r) {
    r.expect_keys({"width", "height", "samples_per_pixel", "max_depth"});
    RenderSettings s;
    if (auto v = r.find("width")) s.width = int(v->integer_in(1, 16384));
    if (auto v = r.find("height")) s.height = int(v->integer_in(1, 16384));
    if (auto v = r.find("samples_per_pixel")) s.samples_per_pixel = int(v->integer_in(1, 4096));
    if (auto v = r.find("max_depth")) s.max_depth = int(v->integer_in(0, 64));
    return s;
  }

  ShadowSettings read_shadows(const JsonReader& r) {
    r.expect_keys({"method", "rays"});
    ShadowSettings s;
    std::string method = r.at("method").one_of({"hard", "beam", "approximate", "stochastic"});
    s.method = method == "hard"          ? ShadowMethod::hard
               : method == "beam"        ? ShadowMethod::beam
               : method == "approximate" ? ShadowMethod::approximate
                                         : ShadowMethod::stochastic;
    if (auto rays = r.find("rays")) {
      if (s.method != ShadowMethod::beam) rays->fail("only the beam method takes a ray count");
      s.beam_rays = int(rays->integer_in(1, 1024));
    }
    return s;
  }

  Ambient read_ambient(const JsonReader& r) {
    Ambient a;
    std::string type = r.at("type").one_of({"constant", "hemispheres"});
    if (type == "constant") {
      r.expect_keys({"type", "color"});
      a.kind = Ambient::Kind::constant;
      a.a = r.at("color").color();
    } else {
      r.expect_keys({"type", "a", "b", "axis", "form"});
      a.kind = Ambient::Kind::hemispheres;
      a.a = r.at("a").color();
      a.b = r.at("b").color();
      if (auto axis = r.find("axis")) a.axis = direction(*axis);
      if (auto form = r.find("form"))
        a.form = form->one_of({"original", "view_factor"}) == "original" ? Ambient::Form::original
                                                                           : Ambient::Form::view_factor;
    }
    return a;
  }

  Background read_background(const JsonReader& r) {
    if (r.raw().is_string()) {
      r.one_of({"ambient"});
      return {.ambient = true};
    }
    return {.ambient = false, .color = r.color()};
  }

  Light read_light(const JsonReader& r) {
    std::string type = r.at("type").one_of({"point", "sphere"});
    Light light;
    if (type == "point") {
      r.expect_keys({"type", "position", "color"});
    } else {
      r.expect_keys({"type", "position", "radius", "color"});
      light.radius = float(r.at("radius").positive());
    }
    light.position = position(r.at("position"));
    light.color = r.color_or("color", glm::vec3(1.0f));
    return light;
  }

  void read_materials(const JsonReader& r) {
    r.expect_object();
    Scene& s = builder_.scene();
    for (const auto& [name, unused] : r.raw().items()) {
      JsonReader m = r.at(name);
      material_ids_[name] = uint32_t(s.materials.size());
      s.materials.push_back(read_material(m));
      s.material_names.push_back(name);
    }
  }

  void read_textures(const JsonReader& r) {
    r.expect_object();
    Scene& s = builder_.scene();
    for (const auto& [name, unused] : r.raw().items()) {
      texture_ids_[name] = int(s.textures.size());
      s.textures.push_back(read_texture(r.at(name)));
      s.texture_names.push_back(name);
    }
  }

  shading::Texture read_texture(const JsonReader& r) {
    std::string type = r.at("type").one_of({"image", "marble", "wood"});
    auto pair = [&](const char* key, glm::vec2 fallback) {
      auto v = r.find(key);
      if (!v) return fallback;
      if (v->size() != 2) v->fail("expected [u, v]");
      return glm::vec2(float((*v)[0].number_in(-1e6, 1e6, false, false)), float((*v)[1].number_in(-1e6, 1e6, false, false)));
    };
    auto colors = [&](glm::vec3& a, glm::vec3& b) {
      if (auto c = r.find("colors")) {
        if (c->size() != 2) c->fail("expected two colours");
        a = (*c)[0].color();
        b = (*c)[1].color();
      }
    };
    uint64_t seed = r.find("seed") ? uint64_t(r.at("seed").integer_in(0, INT64_MAX)) : 0;
    if (type == "image") {
      r.expect_keys({"type", "file", "wrap", "scale", "offset"});
      JsonReader file = r.at("file");
      std::string path = (base_ / file.string()).string();
      Image image;
      try {
        check_input_file(path, kMaxImageFileBytes, file.location(), "image");
        image = read_image(path, [&](int w, int h) {
          budget_.charge(uint64_t(w) * uint64_t(h), SceneBudget::kBytesPerTexel, file.location(),
                         fmt::format("a {}x{} image", w, h));
        });
      } catch (const UserError& e) {
        file.fail(e.problem());
      }
      shading::Wrap wrap[2] = {shading::Wrap::repeat, shading::Wrap::repeat};
      if (auto w = r.find("wrap")) {
        auto one = [](const JsonReader& m) {
          std::string mode = m.one_of({"repeat", "clamp", "mirror"});
          return mode == "repeat" ? shading::Wrap::repeat : mode == "clamp" ? shading::Wrap::clamp : shading::Wrap::mirror;
        };
        if (w->raw().is_array()) {
          if (w->size() != 2) w->fail("expected a mode or [mode_u, mode_v]");
          wrap[0] = one((*w)[0]);
          wrap[1] = one((*w)[1]);
        } else {
          wrap[0] = wrap[1] = one(*w);
        }
      }
      std::vector<glm::vec3> texels;
      texels.reserve(image.pixels.size());
      for (int y = image.height - 1; y >= 0; --y)
        for (int x = 0; x < image.width; ++x) texels.push_back(image.at(x, y));
      return shading::ImageTexture(image.width, image.height, std::move(texels), wrap[0], wrap[1],
                                   pair("scale", {1, 1}), pair("offset", {0, 0}));
    }
    if (type == "marble") {
      r.expect_keys({"type", "colors", "scale", "frequency", "strength", "octaves", "seed"});
      shading::MarbleTexture m;
      colors(m.a, m.b);
      if (auto v = r.find("scale")) m.scale = float(v->number_in(0, 1e6, true, false));
      if (auto v = r.find("frequency")) m.frequency = float(v->number_in(0, 1e6, false, false));
      if (auto v = r.find("strength")) m.strength = float(v->number_in(0, 1e6, false, false));
      if (auto v = r.find("octaves")) m.octaves = int(v->integer_in(1, 16));
      m.noise = shading::PerlinNoise(seed);
      return m;
    }
    r.expect_keys({"type", "colors", "center", "axis", "rings", "scale", "strength", "seed"});
    shading::WoodTexture w;
    colors(w.a, w.b);
    if (auto v = r.find("center")) w.center = position(*v);
    if (auto v = r.find("axis")) w.axis = direction(*v);
    if (auto v = r.find("rings")) w.rings = float(v->number_in(0, 1e6, true, false));
    if (auto v = r.find("scale")) w.scale = float(v->number_in(0, 1e6, true, false));
    if (auto v = r.find("strength")) w.strength = float(v->number_in(0, 1e6, false, false));
    w.noise = shading::PerlinNoise(seed);
    return w;
  }

  // The material's "texture", or -1; a texture replaces the colour, so not both.
  int texture_of(const JsonReader& m) {
    auto t = m.find("texture");
    if (!t) return -1;
    if (m.has("color")) m.at("color").fail("a material takes a color or a texture, not both");
    return id_of(*t, texture_ids_, "texture");
  }

  Material read_material(const JsonReader& r) {
    std::string type = r.at("type").one_of({"diffuse", "metal", "dielectric", "polished"});
    if (type == "diffuse") {
      r.expect_keys({"type", "color", "texture"});
      return shading::Diffuse{.color = r.color_or("color", glm::vec3(0.8f)), .texture = texture_of(r)};
    }
    if (type == "metal") {
      r.expect_keys({"type", "color", "texture", "phong_exponent"});
      shading::Metal m;
      m.color = r.color_or("color", m.color);
      m.texture = texture_of(r);
      if (auto p = r.find("phong_exponent")) m.phong_exponent = float(p->positive());
      return m;
    }
    if (type == "dielectric") {
      r.expect_keys({"type", "ior", "extinction", "phong_exponent", "highlight"});
      shading::Dielectric m;
      if (auto v = r.find("ior")) m.ior = float(v->positive());
      m.extinction = r.color_or("extinction", m.extinction);
      if (auto p = r.find("phong_exponent")) m.phong_exponent = float(p->positive());
      m.highlight = r.color_or("highlight", m.highlight);
      return m;
    }
    r.expect_keys({"type", "color", "texture", "ior", "phong_exponent"});
    shading::Polished m;
    m.color = r.color_or("color", m.color);
    m.texture = texture_of(r);
    if (auto v = r.find("ior")) m.ior = float(v->positive());
    if (auto p = r.find("phong_exponent")) m.phong_exponent = float(p->positive());
    return m;
  }

  uint32_t material_of(const JsonReader& object) { return id_of(object.at("material"), material_ids_, "material"); }

  // The id a name refers to, or an error naming what is defined.
  template <typename Id>
  static Id id_of(const JsonReader& reference, const std::map<std::string, Id>& ids, const char* what) {
    std::string name = reference.string();
    auto it = ids.find(name);
    if (it == ids.end()) {
      std::string known;
      for (const auto& [n, id] : ids) known += (known.empty() ? "" : ", ") + n;
      reference.fail(fmt::format("unknown {} \"{}\" (defined: {})", what, name, known.empty() ? "none" : known));
    }
    return it->second;
  }

  // scale, then rotate, then translate.
  glm::mat4 read_transform(const JsonReader& r) {
    r.expect_keys({"translate", "rotate", "scale"});
    glm::mat4 m(1.0f);
    if (auto t = r.find("translate")) m = glm::translate(m, position(*t));
    if (auto rot = r.find("rotate")) {
      rot->expect_keys({"axis", "degrees"});
      glm::vec3 axis = direction(rot->at("axis"));
      float degrees = float(rot->at("degrees").number_in(-36000, 36000, false, false));
      m = glm::rotate(m, glm::radians(degrees), axis);
    }
    if (auto s = r.find("scale")) {
      glm::vec3 scale = s->raw().is_array() ? s->vec3() : glm::vec3(float(s->number()));
      for (int i = 0; i < 3; ++i)
        if (!(std::abs(scale[i]) > 1e-12f) || std::abs(scale[i]) > kMaxCoordinate)
          s->fail("scale factors must be non-zero and finite");
      m = glm::scale(m, scale);
    }
    return m;
  }

  void add_transformed(TriangleMesh mesh, const std::optional<JsonReader>& transform, uint32_t material) {
    if (transform) {
      glm::mat4 m = read_transform(*transform);
      glm::mat3 normal_matrix = glm::transpose(glm::inverse(glm::mat3(m)));
      for (glm::vec3& v : mesh.vertices) v = glm::vec3(m * glm::vec4(v, 1.0f));
      for (glm::vec3& n : mesh.normals) n = glm::normalize(normal_matrix * n);
      // A mirroring transform flips the winding, and with it the outward side.
      if (glm::determinant(glm::mat3(m)) < 0)
        for (glm::uvec3& t : mesh.triangles) std::swap(t.y, t.z);
    }
    builder_.add_triangles(mesh.vertices, mesh.triangles, mesh.normals, material, mesh.uvs);
  }

  // uv_extent: the texture coordinates at the far corner (1 for quads, the size for planes, so
  // textures on planes repeat per unit of length).
  static TriangleMesh quad_mesh(glm::vec3 corner, glm::vec3 e1, glm::vec3 e2, glm::vec2 uv_extent = {1, 1}) {
    return {{corner, corner + e1, corner + e1 + e2, corner + e2},
            {{0, 1, 2}, {0, 2, 3}},
            {},
            {{0, 0}, {uv_extent.x, 0}, uv_extent, {0, uv_extent.y}}};
  }

  static TriangleMesh box_mesh(glm::vec3 lo, glm::vec3 hi) {
    TriangleMesh m;
    for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
    // Counter-clockwise seen from outside, so Embree's geometric normals point out.
    m.triangles = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
                   {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
    return m;
  }

  void read_object(const JsonReader& r) {
    std::string type = r.at("type").one_of({"sphere", "plane", "quad", "box", "mesh", "model", "sphere_set",
                                            "bezier_patches", "nurbs", "nurbs_set", "volume"});
    if (type == "model") return read_model(r);
    if (type == "bezier_patches" || type == "nurbs" || type == "nurbs_set") return read_splines(r, type);
    if (type == "volume") return read_volume(r);
    if (type == "sphere") {
      r.expect_keys({"type", "center", "radius", "motion", "material"});
      glm::vec3 c = position(r.at("center"));
      float radius = float(r.at("radius").number_in(0, kMaxCoordinate, true, false));
      if (auto motion = r.find("motion")) {
        builder_.add_dynamic(read_bounce(*motion, c, radius, material_of(r)));
      } else {
        builder_.add_spheres({glm::vec4(c, radius)}, material_of(r));
      }
    } else if (type == "plane") {
      r.expect_keys({"type", "point", "normal", "size", "material"});
      glm::vec3 p = position(r.at("point"));
      glm::vec3 n = direction(r.at("normal"));
      float half = float(r.find("size") ? r.at("size").number_in(0, kMaxCoordinate, true, false) / 2 : 1000.0);
      const auto [u, v] = orthonormal_basis(n);
      TriangleMesh q = quad_mesh(p - half * u - half * v, 2 * half * u, 2 * half * v, glm::vec2(2 * half));
      builder_.add_triangles(q.vertices, q.triangles, {}, material_of(r), q.uvs);
    } else if (type == "quad") {
      r.expect_keys({"type", "corner", "edge1", "edge2", "material"});
      glm::vec3 c = position(r.at("corner")), e1 = position(r.at("edge1")), e2 = position(r.at("edge2"));
      if (!(glm::length(glm::cross(e1, e2)) > 1e-12f * glm::length(e1) * glm::length(e2)) || glm::length(e1) == 0)
        r.at("edge2").fail("edge1 and edge2 must be non-zero and not parallel");
      TriangleMesh q = quad_mesh(c, e1, e2);
      builder_.add_triangles(q.vertices, q.triangles, {}, material_of(r), q.uvs);
    } else if (type == "box") {
      r.expect_keys({"type", "min", "max", "transform", "material"});
      glm::vec3 lo = position(r.at("min")), hi = position(r.at("max"));
      for (int i = 0; i < 3; ++i)
        if (!(lo[i] < hi[i])) r.at("max")[size_t(i)].fail("max must exceed min on every axis");
      uint32_t material = material_of(r);
      add_transformed(box_mesh(lo, hi), r.find("transform"), material);
    } else if (type == "mesh") {
      r.expect_keys({"type", "file", "generate", "transform", "smooth", "material"});
      if (r.has("file") == r.has("generate")) r.fail("a mesh needs exactly one of \"file\" and \"generate\"");
      uint32_t material = material_of(r);
      TriangleMesh mesh;
      if (auto file = r.find("file")) {
        mesh = load_mesh_file((base_ / file->string()).string(), name_, file->path());
        budget_.charge(mesh.triangles.size(), SceneBudget::kBytesPerTriangle, file->location(),
                       fmt::format("{} triangles", mesh.triangles.size()));
      } else {
        TorusKnotRecipe knot = read_knot(r.at("generate"));
        const uint64_t triangles = 2 * uint64_t(knot.segments) * uint64_t(knot.sides);
        budget_.charge(triangles, SceneBudget::kBytesPerTriangle, r.at("generate").location(),
                       fmt::format("{} triangles", triangles));
        mesh = make_torus_knot(knot);
      }
      if (auto smooth = r.find("smooth"); smooth && !smooth->boolean()) mesh.normals.clear();
      add_transformed(std::move(mesh), r.find("transform"), material);
    } else {
      r.expect_keys({"type", "file", "generate", "material", "materials"});
      if (r.has("file") == r.has("generate")) r.fail("a sphere_set needs exactly one of \"file\" and \"generate\"");
      if (auto g = r.find("generate"); g && g->has("shape") && g->at("shape").one_of({"uniform", "crack"}) == "crack")
        return read_crack(r);
      if (r.has("materials")) r.at("materials").fail("\"materials\" (one per stress bin) is for the crack generator");
      uint32_t material = material_of(r);
      std::vector<glm::vec4> spheres;
      if (auto file = r.find("file")) {
        spheres = read_sphere_set((base_ / file->string()).string(), name_, file->path(), &budget_);
      } else {
        SphereSetRecipe recipe = read_recipe(r.at("generate"));
        budget_.charge(recipe.count, SceneBudget::kBytesPerSphere, r.at("generate").location(),
                       fmt::format("{} spheres", recipe.count));
        spheres = generate_sphere_set(recipe);
      }
      // One material: the order is free, so the set is traced as groups of eight neighbours.
      sort_along_morton_curve(spheres);
      std::vector<SceneBuilder::SphereRun> runs;
      runs.push_back({.spheres = std::move(spheres), .material_index = {}, .neighbours_by_eight = true});
      builder_.add_spheres(std::move(runs), {material});
    }
  }

  // The isosurface of a scalar volume: from a NRRD or raw file, or generated.
  void read_volume(const JsonReader& r) {
    r.expect_keys({"type", "file", "raw", "generate", "isovalue", "inside", "center", "size", "material"});
    uint32_t material = material_of(r);
    if (builder_.volume_count() >= kMaxVolumes) r.fail(fmt::format("a scene holds at most {} volumes", kMaxVolumes));
    if (r.has("file") == r.has("generate")) r.fail("a volume needs exactly one of \"file\" and \"generate\"");
    ScalarVolume volume;
    Isosurface::Inside inside = Isosurface::Inside::above;
    if (auto file = r.find("file")) {
      const std::string path = (base_ / file->string()).string();
      const std::string extension = std::filesystem::path(path).extension().string();
      if (auto raw = r.find("raw")) {
        volume = read_raw_volume(path, read_raw_layout(*raw), file->location(), &budget_);
        if (auto spacing = raw->find("spacing")) {
          if (spacing->size() != 3) spacing->fail("expected three spacings");
          for (int a = 0; a < 3; ++a) volume.spacing[a] = float((*spacing)[size_t(a)].number_in(0, 1e6, true, false));
        }
      } else if (extension == ".nrrd" || extension == ".nhdr") {
        volume = read_nrrd_volume(path, file->location(), &budget_);
      } else {
        file->fail("a volume file is NRRD (.nrrd, .nhdr), or raw samples described by \"raw\"");
      }
    } else {
      if (r.has("raw")) r.at("raw").fail("\"raw\" describes a file; a generated volume has none");
      const JsonReader g = r.at("generate");
      g.expect_keys({"shape", "samples", "frequency", "alpha"});
      VolumeRecipe recipe;
      recipe.shape = g.at("shape").one_of({"marschner_lobb", "sphere_distance"}) == "marschner_lobb"
                         ? VolumeShape::marschner_lobb
                         : VolumeShape::sphere_distance;
      if (auto v = g.find("samples")) recipe.samples = int(v->integer_in(2, kMaxVolumeSide));
      if (auto v = g.find("frequency")) recipe.frequency = float(v->number_in(0, 1000, false, false));
      if (auto v = g.find("alpha")) recipe.alpha = float(v->number_in(0, 1000, false, false));
      budget_.charge(uint64_t(recipe.samples) * uint64_t(recipe.samples) * uint64_t(recipe.samples),
                     SceneBudget::kBytesPerVoxel, g.location(), "volume samples");
      volume = generate_volume(recipe);
      // A distance grows outward: its inside is below the isovalue.
      if (recipe.shape == VolumeShape::sphere_distance) inside = Isosurface::Inside::below;
    }
    if (auto v = r.find("inside")) inside = v->one_of({"above", "below"}) == "above" ? Isosurface::Inside::above
                                                                                     : Isosurface::Inside::below;
    const glm::vec2 range = volume.range();
    if (!(range.x < range.y)) r.fail(fmt::format("the volume is constant ({:g}): it has no isosurface", range.x));
    float isovalue = 0.5f * (range.x + range.y);
    if (auto v = r.find("isovalue")) {
      double iso = v->number();
      if (!(iso >= range.x && iso <= range.y))
        v->fail(fmt::format("{:g} is outside the volume's values [{:g}, {:g}]", iso, range.x, range.y));
      isovalue = float(iso);
    }
    // The box: centred at `center`, its longest side `size`, its shape the grid's (spacing).
    const glm::vec3 center = r.has("center") ? position(r.at("center")) : glm::vec3(0.0f);
    const float side = r.has("size") ? float(r.at("size").number_in(0, kMaxCoordinate, true, false)) : 2.0f;
    const glm::vec3 extent = volume.extent();
    const glm::vec3 half = 0.5f * side * extent / std::max({extent.x, extent.y, extent.z});
    const size_t index = builder_.volume_count();
    builder_.add_isosurface(
        std::make_unique<Isosurface>(std::move(volume), center - half, center + half, isovalue, inside, index),
        material);
  }

  RawVolumeLayout read_raw_layout(const JsonReader& r) {
    r.expect_keys({"size", "type", "endian", "header_bytes", "spacing"});
    RawVolumeLayout layout;
    const JsonReader size = r.at("size");
    if (size.size() != 3) size.fail("expected three sizes [x, y, z]");
    for (int a = 0; a < 3; ++a) layout.size[a] = int(size[size_t(a)].integer_in(2, kMaxVolumeSide));
    layout.type = parse_sample_type(r.at("type").string(), r.at("type").location());
    if (auto e = r.find("endian")) layout.big_endian = e->one_of({"little", "big"}) == "big";
    if (auto h = r.find("header_bytes")) layout.header_bytes = size_t(h->integer_in(0, int64_t(kMaxVolumeFileBytes)));
    return layout;
  }

  // Spline surfaces: traced directly, or tessellated into triangles when asked (to compare).
  void read_splines(const JsonReader& r, const std::string& type) {
    std::vector<BezierPatch> patches;
    if (type == "bezier_patches") {
      r.expect_keys({"type", "file", "transform", "subdivision_depth", "tessellate", "material"});
      patches = read_bpt_file((base_ / r.at("file").string()).string(), name_, r.at("file").path());
    } else if (type == "nurbs") {
      r.expect_keys({"type", "degree", "knots_u", "knots_v", "control_points", "weights", "generate", "transform",
                     "subdivision_depth", "tessellate", "material"});
      if (auto g = r.find("generate")) {
        for (const char* key : {"degree", "knots_u", "knots_v", "control_points", "weights"})
          if (r.has(key)) r.at(key).fail("a generated surface takes no control net");
        patches = to_bezier_patches(read_nurbs_recipe(*g));
      } else {
        patches = to_bezier_patches(read_nurbs(r, true));
      }
    } else {
      r.expect_keys({"type", "file", "transform", "subdivision_depth", "tessellate", "material"});
      JsonReader file = r.at("file");
      std::string path = (base_ / file.string()).string();
      if (!std::filesystem::exists(path)) file.fail(fmt::format("\"{}\" does not exist", path));
      nlohmann::json doc = parse_json_file(path);
      JsonReader surfaces = JsonReader(doc, path).at("surfaces");
      if (surfaces.size() == 0) surfaces.fail("no surfaces");
      for (size_t i = 0; i < surfaces.size(); ++i) {
        std::vector<BezierPatch> more = to_bezier_patches(read_nurbs(surfaces[i], false));
        patches.insert(patches.end(), more.begin(), more.end());
      }
    }
    if (auto t = r.find("transform")) {
      glm::mat4 m = read_transform(*t);
      for (BezierPatch& p : patches) transform_patch(p, m);
    }
    int depth = r.find("subdivision_depth") ? int(r.at("subdivision_depth").integer_in(0, 8)) : 4;
    // Every leaf costs a box and its sub-patch at load time: keep loading to seconds.
    if (!r.has("tessellate") && (uint64_t(patches.size()) << (2 * depth)) > (uint64_t(1) << 22))
      (r.has("subdivision_depth") ? r.at("subdivision_depth") : r)
          .fail(fmt::format("{} patches x 4^{} leaves exceeds 4 million leaves: subdivide less", patches.size(), depth));
    if (!r.has("tessellate")) {
      const uint64_t leaves = uint64_t(patches.size()) << (2 * depth);
      budget_.charge(leaves, SceneBudget::kBytesPerSplineLeaf,
                     (r.has("subdivision_depth") ? r.at("subdivision_depth") : r).location(),
                     fmt::format("{} spline leaves", leaves));
    }
    uint32_t material = material_of(r);
    if (auto n = r.find("tessellate")) {
      if (r.has("subdivision_depth")) n->fail("a tessellated surface has no subdivision depth");
      int quads = int(n->integer_in(1, 1024));
      if (uint64_t(quads) * uint64_t(quads) * patches.size() > 50'000'000) n->fail("more than 50 million quads");
      const uint64_t triangles = 2 * uint64_t(quads) * uint64_t(quads) * patches.size();
      budget_.charge(triangles, SceneBudget::kBytesPerTriangle, n->location(),
                     fmt::format("{} triangles of tessellation", triangles));
      TriangleMesh t = tessellate(patches, quads);
      builder_.add_triangles(t.vertices, t.triangles, t.normals, material, t.uvs);
    } else {
      builder_.add_splines(std::move(patches), depth, material);
    }
  }

  // A NURBS control net. In scene files: "degree": [du, dv]; in surface files (the layout of
  // ../shared/data/nurbs_impeller): degree_u, degree_v, n_u, n_v and metadata we ignore.
  NurbsSurface read_nurbs(const JsonReader& r, bool scene_form) {
    NurbsSurface s;
    if (scene_form) {
      JsonReader degree = r.at("degree");
      if (degree.size() != 2) degree.fail("expected [degree_u, degree_v]");
      s.degree_u = int(degree[0].integer_in(1, 15));
      s.degree_v = int(degree[1].integer_in(1, 15));
    } else {
      s.degree_u = int(r.at("degree_u").integer_in(1, 15));
      s.degree_v = int(r.at("degree_v").integer_in(1, 15));
    }
    auto knots = [&](const char* key, int degree) {
      JsonReader k = r.at(key);
      std::vector<double> out;
      for (size_t i = 0; i < k.size(); ++i) out.push_back(k[i].number_in(-kMaxCoordinate, kMaxCoordinate, false, false));
      if (out.size() < size_t(2 * degree + 2)) k.fail(fmt::format("needs at least {} knots", 2 * degree + 2));
      return out;
    };
    s.knots_u = knots("knots_u", s.degree_u);
    s.knots_v = knots("knots_v", s.degree_v);
    s.count_u = int(s.knots_u.size()) - s.degree_u - 1;
    s.count_v = int(s.knots_v.size()) - s.degree_v - 1;
    if (!scene_form) {
      if (r.at("n_u").integer() != s.count_u) r.at("n_u").fail("does not match knots_u and degree_u");
      if (r.at("n_v").integer() != s.count_v) r.at("n_v").fail("does not match knots_v and degree_v");
    }
    JsonReader points = r.at("control_points");
    for (size_t i = 0; i < points.size(); ++i) s.points.push_back(position(points[i]));
    if (auto w = r.find("weights")) {
      for (size_t i = 0; i < w->size(); ++i) s.weights.push_back((*w)[i].positive());
    } else {
      s.weights.assign(s.points.size(), 1.0);
    }
    if (auto problem = find_nurbs_problem(s)) {
      if (problem->find("weight") != std::string::npos && r.has("weights")) r.at("weights").fail(*problem);
      if (problem->find("control points") != std::string::npos) points.fail(*problem);
      if (problem->find("knots_v") != std::string::npos) r.at("knots_v").fail(*problem);
      if (problem->find("knots_u") != std::string::npos) r.at("knots_u").fail(*problem);
      r.fail(*problem);
    }
    return s;
  }

  NurbsSurface read_nurbs_recipe(const JsonReader& r) {
    std::string shape = r.at("shape").one_of({"sphere", "torus"});
    glm::vec3 center = r.find("center") ? position(r.at("center")) : glm::vec3(0.0f);
    if (shape == "sphere") {
      r.expect_keys({"shape", "center", "radius"});
      return make_nurbs_sphere(center, float(r.at("radius").number_in(0, kMaxCoordinate, true, false)));
    }
    r.expect_keys({"shape", "center", "major_radius", "minor_radius"});
    float major = float(r.at("major_radius").number_in(0, kMaxCoordinate, true, false));
    float minor = float(r.at("minor_radius").number_in(0, major, true, true));
    return make_nurbs_torus(center, major, minor);
  }

  BouncingSphere read_bounce(const JsonReader& r, glm::vec3 center, float radius, uint32_t material) {
    r.expect_keys({"type", "floor", "gravity", "speed", "up"});
    r.at("type").one_of({"bounce"});
    glm::vec3 up = r.find("up") ? direction(r.at("up")) : glm::vec3(0, 1, 0);
    float floor = float(r.at("floor").number_in(-kMaxCoordinate, kMaxCoordinate, false, false));
    float gravity = r.find("gravity") ? float(r.at("gravity").number_in(0, 1e4, true, false)) : 9.81f;
    float speed = r.find("speed") ? float(r.at("speed").number_in(-1e4, 1e4, false, false)) : 0.0f;
    if (glm::dot(center, up) - radius < floor - 1e-6f * (1.0f + std::abs(floor)))
      r.at("floor").fail("the ball starts below its floor (center . up - radius < floor)");
    BouncingSphere b = BouncingSphere::starting_at(center, radius, up, floor, gravity, speed);
    b.material = material;
    if (!(b.period() > 0.0f)) r.fail("the ball never leaves the floor: give it a height or a speed");
    return b;
  }

  TorusKnotRecipe read_knot(const JsonReader& r) {
    r.expect_keys({"shape", "p", "q", "radius", "tube_radius", "segments", "sides"});
    r.at("shape").one_of({"torus_knot"});
    TorusKnotRecipe k;
    if (auto v = r.find("p")) k.p = int(v->integer_in(1, 100));
    if (auto v = r.find("q")) k.q = int(v->integer_in(1, 100));
    if (auto v = r.find("radius")) k.radius = float(v->number_in(0, kMaxCoordinate, true, false));
    if (auto v = r.find("tube_radius")) k.tube_radius = float(v->number_in(0, kMaxCoordinate, true, false));
    if (auto v = r.find("segments")) k.segments = int(v->integer_in(3, 100000));
    if (auto v = r.find("sides")) k.sides = int(v->integer_in(3, 10000));
    if (int64_t(k.segments) * k.sides > 50'000'000) r.fail("segments x sides exceeds 50 million vertices");
    return k;
  }

  // The crack generator's particles, one object: each stress bin its own material.
  void read_crack(const JsonReader& r) {
    if (r.has("material")) r.at("material").fail("a crack's spheres take \"materials\", one per stress bin");
    const JsonReader names = r.at("materials");
    if (names.size() < 1 || names.size() > 16) names.fail("expected 1 to 16 materials, low stress to high");
    std::vector<uint32_t> materials;
    for (size_t i = 0; i < names.size(); ++i) materials.push_back(id_of(names[i], material_ids_, "material"));
    const JsonReader g = r.at("generate");
    g.expect_keys({"shape", "count", "seed", "min", "max", "opening", "tip"});
    CrackRecipe recipe;
    recipe.count = uint64_t(g.at("count").integer_in(1, 100'000'000));
    if (auto s = g.find("seed")) recipe.seed = uint64_t(s->integer_in(0, INT64_MAX));
    recipe.lower = position(g.at("min"));
    recipe.upper = position(g.at("max"));
    for (int i = 0; i < 3; ++i)
      if (!(recipe.lower[i] < recipe.upper[i])) g.at("max")[size_t(i)].fail("max must be above min");
    // Up to a fifth of the block: the faces' displacement decays over a tenth of it, which then
    // still leaves the gap empty.
    if (auto o = g.find("opening")) recipe.opening = float(o->number_in(0, 0.2, false, false));
    if (auto t = g.find("tip")) recipe.tip = float(t->number_in(0, 1, false, false));
    recipe.bins = int(materials.size());
    const glm::ivec3 lattice = crack_lattice(recipe);  // the count, rounded to a lattice
    const uint64_t points = uint64_t(lattice.x) * uint64_t(lattice.y) * uint64_t(lattice.z);
    budget_.charge(points, SceneBudget::kBytesPerSphere, g.location(),
                   fmt::format("{} spheres ({} x {} x {})", points, lattice.x, lattice.y, lattice.z));
    CrackSpheres crack = generate_crack_spheres(recipe);
    std::vector<SceneBuilder::SphereRun> runs;
    for (CrackSpheres::Run& run : crack.runs)
      runs.push_back({.spheres = std::move(run.spheres), .material_index = std::move(run.bins), .neighbours_by_eight = true});
    builder_.add_spheres(std::move(runs), materials);
  }

  SphereSetRecipe read_recipe(const JsonReader& r) {
    r.expect_keys({"shape", "count", "seed", "min", "max", "radius"});
    SphereSetRecipe recipe;
    recipe.count = uint64_t(r.at("count").integer_in(1, 100'000'000));
    if (auto s = r.find("seed")) recipe.seed = uint64_t(s->integer_in(0, INT64_MAX));
    recipe.lower = position(r.at("min"));
    recipe.upper = position(r.at("max"));
    for (int i = 0; i < 3; ++i)
      if (!(recipe.lower[i] <= recipe.upper[i])) r.at("max")[size_t(i)].fail("max must not be below min");
    JsonReader radius = r.at("radius");
    if (radius.size() != 2) radius.fail("expected [min_radius, max_radius]");
    recipe.min_radius = float(radius[0].positive());
    recipe.max_radius = float(radius[1].number_in(recipe.min_radius, kMaxCoordinate, false, false));
    return recipe;
  }

  JsonReader root_;
  std::string name_;
  std::filesystem::path base_;
  SceneBuilder builder_;
  SceneBudget budget_;
  std::map<std::string, uint32_t> material_ids_;
  std::map<std::string, int> texture_ids_;
  std::vector<ModelCamera> model_cameras_;
  std::vector<Light> model_lights_;
  bool models_placed_ = false;

 public:
  bool whole_model_ = false;  // the document stands for a model file given as the scene
};

}  // namespace

Scene load_scene_json(const nlohmann::json& document, const std::string& name, const std::filesystem::path& base_dir,
                      bool model_file) {
  Loader loader(document, name, base_dir);
  loader.whole_model_ = model_file;
  return loader.load();
}

nlohmann::json model_scene_document(const std::string& path) {
  // The beam method: the same picture every time. The ambient stands for what a path tracer's
  // bounces would add, which these lights do not: what the lights miss is dim, not black.
  return {{"name", std::filesystem::path(path).stem().string()},
          {"shadows", {{"method", "beam"}}},
          {"ambient", {{"type", "constant"}, {"color", {0.15, 0.15, 0.15}}}},
          {"objects", {{{"type", "model"}, {"file", std::filesystem::path(path).filename().string()}}}}};
}

Scene load_scene_file(const std::string& path) {
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  if (is_model_file(path)) return load_scene_json(model_scene_document(path), path, base, true);
  return load_scene_json(parse_json_file(path), path, base);
}

Scene load_builtin_scene() {
  nlohmann::json document = parse_json_text(kBuiltinSceneJson, "<built-in scene>");
  return load_scene_json(document, "<built-in scene>", std::filesystem::current_path());
}

std::shared_ptr<const Scene> shared_builtin_scene() {
  static const std::shared_ptr<const Scene> scene = std::make_shared<const Scene>(load_builtin_scene());
  return scene;
}

}  // namespace frameless
