#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <memory>
#include <thread>

#include "cmd/commands.h"
#include "cmd/scene_argument.h"
#include "render/still.h"
#include "scene/camera_path.h"
#include "scene/isosurface.h"
#include "util/progress.h"
#include "util/user_error.h"

namespace frameless::cmd {
namespace {

struct RenderOptions {
  std::string scene;
  std::string output;
  int width = 0;   // 0: the scene's
  int height = 0;  // 0: the scene's
  int spp = 0;     // 0: the scene's
  int threads = 0; // 0: every core
  float time = 0.0f;
  std::string camera_path;  // render every camera of this file into one raw file
  std::string camera;       // a camera's JSON (text or file), instead of the scene's
  std::vector<float> eye, look_at, up;  // each 3 numbers, over the camera's
  float fov = 0.0f;                     // 0: the camera's
  SceneOverrides overrides;
  std::string aov;  // "": every AOV for EXR, none otherwise
  std::vector<float> isovalues;  // the first volumes' isovalues, over the scene's
};

// The volumes' isovalues: --isovalue's, in the scene's order, each within its volume's values.
std::array<float, kMaxVolumes> chosen_isovalues(const RenderOptions& o, const Scene& scene) {
  std::array<float, kMaxVolumes> chosen = SceneState().isovalues;
  const auto& volumes = scene.volumes();
  if (o.isovalues.size() > volumes.size())
    throw UserError(fmt::format("--isovalue: {} values, but the scene \"{}\" has {} volumes", o.isovalues.size(),
                                scene.name, volumes.size()));
  for (size_t i = 0; i < o.isovalues.size(); ++i) {
    const glm::vec2 range = volumes[i]->range();
    if (!(o.isovalues[i] >= range.x && o.isovalues[i] <= range.y))
      throw UserError(fmt::format("--isovalue: {} is outside volume {}'s values [{}, {}]", o.isovalues[i], i, range.x,
                                  range.y));
    chosen[i] = o.isovalues[i];
  }
  return chosen;
}

// The scene's camera, or the one --camera gives, with --eye, --look-at, --up and --fov over it.
CameraSpec chosen_camera(const RenderOptions& o, const Scene& scene) {
  CameraSpec c = o.camera.empty() ? scene.camera : read_camera_json(o.camera);
  auto vec = [](const std::vector<float>& v) { return glm::vec3(v[0], v[1], v[2]); };
  if (!o.eye.empty()) c.eye = vec(o.eye);
  if (!o.look_at.empty()) c.look_at = vec(o.look_at);
  if (!o.up.empty()) c.up = vec(o.up);
  if (o.fov > 0.0f) c.fov_degrees = o.fov;
  if (auto problem = find_camera_problem(c))
    throw UserError(fmt::format("the camera: {} {}", problem->field == "look_at" ? "--look-at" : "--" + problem->field,
                                problem->problem));
  return c;
}

// Fails before the render, not after it, when the image could never be written.
void check_output_path(const std::string& path) {
  std::filesystem::path p(path);
  std::filesystem::path dir = p.parent_path().empty() ? "." : p.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw UserError({path, ""}, fmt::format("cannot write: directory \"{}\" does not exist", dir.string()));
  if (std::filesystem::is_directory(p, ec)) throw UserError({path, ""}, "cannot write: it is a directory");
  if (!can_write_image(path)) {
    throw UserError({path, ""}, fmt::format("cannot write images of type \"{}\" (try .png, .jpg or .exr)",
                                            p.extension().string()));
  }
}

bool is_raw_output(const std::string& path) { return std::filesystem::path(path).extension() == ".rgb"; }

// One frame after another, each width x height x 3 bytes, rows top to bottom, the bytes the
// display holds: what a client that applied every delta of a still camera has.
void write_raw_frame(std::FILE* out, const Image& image, const std::string& path) {
  std::vector<uint8_t> bytes(image.pixels.size() * 3);
  for (size_t i = 0; i < image.pixels.size(); ++i) {
    uint32_t p = pack_rgba8(image.pixels[i]);
    bytes[3 * i] = uint8_t(p), bytes[3 * i + 1] = uint8_t(p >> 8), bytes[3 * i + 2] = uint8_t(p >> 16);
  }
  if (std::fwrite(bytes.data(), 1, bytes.size(), out) != bytes.size())
    throw UserError({path, ""}, "cannot write: the disk is full or the file went away");
}

int run_camera_path(const RenderOptions& o, const Scene& scene, StillSettings s) {
  std::vector<CameraPathFrame> frames = read_camera_path(o.camera_path);
  std::filesystem::path dir = std::filesystem::path(o.output).parent_path();
  std::error_code ec;
  if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
    throw UserError({o.output, ""}, fmt::format("cannot write: directory \"{}\" does not exist", dir.string()));
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> out(std::fopen(o.output.c_str(), "wb"), &std::fclose);
  if (!out) throw UserError({o.output, ""}, "cannot write: the file cannot be created");
  double seconds = 0.0;
  RayCounts rays;
  for (const CameraPathFrame& f : frames) {
    s.state.time = f.time;
    StillResult r = render_still(scene, f.camera, s);
    write_raw_frame(out.get(), r.image, o.output);
    seconds += r.seconds;
    rays += r.rays;
  }
  fmt::print("rendered {} frames of \"{}\" at {}x{}, {} spp, {} threads in {:.3f} s ({}) -> {}\n", frames.size(),
             scene.name, s.width, s.height, s.samples_per_pixel, s.threads, seconds,
             progress::format_rate(seconds > 0 ? double(rays.total()) / seconds : 0.0, "rays"), o.output);
  return 0;
}

// The AOVs the output gets: all of them in an EXR unless --aov picks; none elsewhere.
std::vector<Aov> chosen_aovs(const RenderOptions& o) {
  if (!o.aov.empty() && o.aov != "none" && (!o.camera_path.empty() || !holds_aovs(o.output)))
    throw UserError(fmt::format("--aov: only EXR files hold AOVs, not {}",
                                o.camera_path.empty() ? std::filesystem::path(o.output).extension().string()
                                                      : std::string("a camera path's raw frames")));
  if (!o.camera_path.empty() || !holds_aovs(o.output)) return {};
  return parse_aovs(o.aov.empty() ? "all" : o.aov);
}

int run_render(const RenderOptions& o) {
  if (o.camera_path.empty()) check_output_path(o.output);
  else if (!is_raw_output(o.output))
    throw UserError({o.output, ""}, "a camera path renders into one raw file: name it *.rgb");
  const std::vector<Aov> aovs = chosen_aovs(o);
  progress::Display display;  // the load's and the render's progress, when either takes a while
  Scene scene = load_scene_argument(o.scene, o.overrides);
  StillSettings s;
  s.width = o.width ? o.width : scene.settings.width;
  s.height = o.height ? o.height : scene.settings.height;
  s.samples_per_pixel = o.spp ? o.spp : scene.settings.samples_per_pixel;
  s.threads = resolve_threads(o.threads);
  s.state.time = o.time;
  s.state.isovalues = chosen_isovalues(o, scene);
  if (!o.camera_path.empty()) return run_camera_path(o, scene, s);
  s.channels = is_float_format(o.output);  // float files get the linear radiance
  StillResult r = render_still(scene, chosen_camera(o, scene), s);
  write_image(r.image, o.output, s.channels ? &r.channels : nullptr, aovs);
  fmt::print("rendered \"{}\" at {}x{}, {} spp, {} threads in {:.3f} s ({}) -> {}\n", scene.name, s.width, s.height,
             s.samples_per_pixel, s.threads, r.seconds, progress::format_rate(double(r.rays.total()) / r.seconds, "rays"),
             o.output);
  return 0;
}

}  // namespace

Action add_render_command(CLI::App& app) {
  auto options = std::make_shared<RenderOptions>();
  CLI::App* c = app.add_subcommand("render", "Render a still image of a scene");
  add_scene_argument(c, options->scene);
  c->add_option("-o,--output", options->output,
                 "Output image; the format follows the extension: .png, .jpg (8-bit), .exr, .tif (float, linear)")
      ->required();
  c->add_option("--width", options->width, "Image width in pixels (default: the scene's)")
      ->check(CLI::Range(1, 16384))
      ->default_str("");
  c->add_option("--height", options->height, "Image height in pixels (default: the scene's)")
      ->check(CLI::Range(1, 16384))
      ->default_str("");
  c->add_option("--spp", options->spp, "Samples per pixel (default: the scene's)")
      ->check(CLI::Range(1, 4096))
      ->default_str("");
  add_threads_option(c, options->threads);
  add_shadow_options(c, options->overrides);
  c->add_option("--time", options->time, "Scene time in seconds: where moving objects are (default 0)");
  c->add_option("--isovalue", options->isovalues,
                 "The isovalue of each volume, in the scene's order (default: the scene's own)")
      ->take_all();
  c->add_option("--camera", options->camera,
                 "A camera as JSON, {\"eye\", \"look_at\", \"up\", \"fov\"} (what the page copies), or a file of it");
  c->add_option("--eye", options->eye, "Eye position X Y Z (over the camera's)")->expected(3);
  c->add_option("--look-at", options->look_at, "Point looked at X Y Z")->expected(3);
  c->add_option("--up", options->up, "Up direction X Y Z")->expected(3);
  c->add_option("--fov", options->fov, "Vertical field of view in degrees")->check(CLI::Range(0.001f, 179.999f))->default_str("");
  c->add_option("--aov", options->aov,
                 "Per-pixel channels an EXR output holds beside R G B: depth (Z), normal (N.X N.Y N.Z), object (id), "
                 "comma-separated; all or none (default: all, for .exr)")
      ->default_str("");
  c->add_option("--camera-path", options->camera_path,
                 "JSON file of cameras ({\"cameras\": [{\"eye\", \"look_at\", \"up\", \"fov\", \"time\"}, ...]}): "
                 "render each into one raw RGB8 file (-o NAME.rgb), frame after frame")
      ->check(CLI::ExistingFile);
  return [c, options] { return c->parsed() ? run_render(*options) : -1; };
}

}  // namespace frameless::cmd
