#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <filesystem>
#include <memory>
#include <thread>

#include "cmd/commands.h"
#include "cmd/scene_argument.h"
#include "render/still.h"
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
  SceneOverrides overrides;
};

// Fails before the render, not after it, when the image could never be written.
void check_output_path(const std::string& path) {
  std::filesystem::path p(path);
  std::filesystem::path dir = p.parent_path().empty() ? "." : p.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    throw UserError({path, ""}, fmt::format("cannot write: directory \"{}\" does not exist", dir.string()));
  if (std::filesystem::is_directory(p, ec)) throw UserError({path, ""}, "cannot write: it is a directory");
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
  if (!out) {
    OIIO::geterror();
    throw UserError({path, ""}, fmt::format("cannot write images of type \"{}\" (try .png, .jpg or .exr)",
                                            p.extension().string()));
  }
}

int run_render(const RenderOptions& o) {
  check_output_path(o.output);
  Scene scene = load_scene_argument(o.scene, o.overrides);
  StillSettings s;
  s.width = o.width ? o.width : scene.settings.width;
  s.height = o.height ? o.height : scene.settings.height;
  s.samples_per_pixel = o.spp ? o.spp : scene.settings.samples_per_pixel;
  s.threads = resolve_threads(o.threads);
  s.time = o.time;
  StillResult r = render_still(scene, scene.camera, s);
  write_image(r.image, o.output);
  fmt::print("rendered \"{}\" at {}x{}, {} spp, {} threads in {:.3f} s ({:.2f} Mrays/s) -> {}\n", scene.name, s.width,
             s.height, s.samples_per_pixel, s.threads, r.seconds, double(r.rays.total()) / r.seconds * 1e-6, o.output);
  return 0;
}

}  // namespace

Action add_render_command(CLI::App& app) {
  auto options = std::make_shared<RenderOptions>();
  CLI::App* c = app.add_subcommand("render", "Render a still image of a scene");
  add_scene_argument(c, options->scene);
  c->add_option("-o,--output", options->output, "Output image; the format follows the extension (.png, .jpg, .exr)")
      ->required();
  c->add_option("--width", options->width, "Image width in pixels (default: the scene's)")->check(CLI::Range(1, 16384));
  c->add_option("--height", options->height, "Image height in pixels (default: the scene's)")->check(CLI::Range(1, 16384));
  c->add_option("--spp", options->spp, "Samples per pixel (default: the scene's)")->check(CLI::Range(1, 4096));
  add_threads_option(c, options->threads);
  add_shadow_options(c, options->overrides);
  c->add_option("--time", options->time, "Scene time in seconds: where moving objects are (default 0)");
  return [c, options] { return c->parsed() ? run_render(*options) : -1; };
}

}  // namespace frameless::cmd
