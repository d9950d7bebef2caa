#include <fmt/format.h>

#include <memory>
#include <thread>

#include "cmd/commands.h"
#include "cmd/scene_argument.h"
#include "engine/engine.h"
#include "net/protocol.h"
#include "net/server.h"
#include "util/log.h"

namespace frameless::cmd {
namespace {

struct ServeArguments {
  std::string scene;
  std::string bind = "127.0.0.1";
  int port = 8080;
  int threads = 0;
  int width = 1280;
  int height = 720;
  std::string mode = "frameless";
  std::string web_root = std::string(FRAMELESS_SOURCE_DIR) + "/client/web";
  std::string vendor_root = std::string(FRAMELESS_SOURCE_DIR) + "/node_modules";
};

int run_serve(const ServeArguments& a) {
  std::shared_ptr<const Scene> scene = std::make_shared<Scene>(load_scene_argument(a.scene));
  const int threads = resolve_threads(a.threads);
  engine::Engine engine(threads);
  net::ServerOptions options;
  options.bind = a.bind;
  options.port = uint16_t(a.port);
  options.web_root = a.web_root;
  options.vendor_root = a.vendor_root;
  options.defaults.mode = a.mode == "sync" ? engine::Mode::sync : engine::Mode::frameless;
  options.defaults.width = a.width;
  options.defaults.height = a.height;
  net::Server server(engine, scene, options);
  uint16_t port = server.listen();
  std::string host = a.bind.find(':') != std::string::npos ? "[" + a.bind + "]" : a.bind;
  fmt::print("frameless: serving \"{}\" ({} mode, {}x{}, {} render threads) at http://{}:{}/\n", scene->name, a.mode,
             a.width, a.height, threads, host, port);
  std::fflush(stdout);
  server.run();
  log::info("stopped");
  return 0;
}

}  // namespace

Action add_serve_command(CLI::App& app) {
  auto a = std::make_shared<ServeArguments>();
  CLI::App* c = app.add_subcommand("serve", "Serve the interactive renderer over HTTP and WebSocket");
  add_scene_argument(c, a->scene);
  c->add_option("--port", a->port, "TCP port (0: any free one; the URL line says which)")->check(CLI::Range(0, 65535));
  c->add_option("--bind", a->bind, "Address to listen on (127.0.0.1, ::1, 0.0.0.0, ...)");
  add_threads_option(c, a->threads);
  c->add_option("--width", a->width, "Default View width")->check(CLI::Range(net::kMinSize, net::kMaxWidth));
  c->add_option("--height", a->height, "Default View height")->check(CLI::Range(net::kMinSize, net::kMaxHeight));
  c->add_option("--mode", a->mode, "frameless or sync")->check(CLI::IsMember({"frameless", "sync"}));
  c->add_option("--web-root", a->web_root, "Folder of the browser client");
  c->add_option("--vendor-root", a->vendor_root, "Folder of the npm packages the browser client imports");
  return [c, a] { return c->parsed() ? run_serve(*a) : -1; };
}

}  // namespace frameless::cmd
