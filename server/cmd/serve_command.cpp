#include <fmt/format.h>

#include <cstdlib>
#include <algorithm>
#include <atomic>
#include <exception>
#include <memory>
#include <optional>
#include <csignal>
#include <thread>

#include "cluster/front_link.h"
#include "cluster/mpi_job.h"
#include "cluster/replica_link.h"
#include "cluster/ticket_window.h"
#include "cmd/commands.h"
#include "embree/isa.h"
#include "embree/packet_width.h"
#include "cmd/scene_argument.h"
#include "engine/engine.h"
#include "image/image_codec.h"
#include "net/protocol.h"
#include "net/server.h"
#include "util/log.h"
#include "util/progress.h"
#include "util/user_error.h"

namespace frameless::cmd {
namespace {

struct ServeArguments {
  std::vector<std::string> scenes;
  SceneOverrides overrides;  // applied to every scene served
  std::string bind = "127.0.0.1";
  int port = 8080;
  int threads = 0;
  int width = 0;   // 0: the scene's render size
  int height = 0;
  std::string mode = "frameless";
  int chunk_size = 256;
  std::string chunk_order = "static";
  bool coarse_while_moving = false;
  std::string web_root = std::string(FRAMELESS_SOURCE_DIR) + "/client/web";
  std::string vendor_root = std::string(FRAMELESS_SOURCE_DIR) + "/node_modules";
  std::vector<std::string> allow_origins;
  std::string token;
  bool insecure_no_token = false;
  net::ServiceLimits limits;
  size_t max_view_memory_mib = net::ServiceLimits{}.max_view_memory_bytes >> 20;
  bool mpi = false;
};

std::atomic<bool> replica_stop_requested{false};

// A rank other than the front (cluster/replica_link.h): the same scenes, its slots of every View,
// until the front says stop (or a signal; mpirun forwards SIGTERM to every rank).
int run_replica(ServeArguments& a, cluster::MpiJob& job, cluster::TicketWindow& window, engine::RenderSlots slots,
                int threads) {
  std::signal(SIGTERM, [](int) { replica_stop_requested.store(true); });
  std::signal(SIGINT, [](int) { replica_stop_requested.store(true); });
  SceneCatalog scenes;
  try {
    scenes = load_scene_catalog(a.scenes, a.overrides);
  } catch (const UserError&) {
    return 2;  // the front loads the same scenes and says what is wrong, once
  }
  engine::Engine engine(threads, slots);
  cluster::ReplicaLink link(job, window, engine, scenes);
  log::info("rank {}: rendering slots {}..{} of {}", job.rank(), slots.first, slots.first + threads - 1, slots.total);
  link.run(replica_stop_requested);
  return 0;
}

int run_serve(ServeArguments& a, cluster::MpiJob* job = nullptr, engine::RenderSlots slots = {},
              cluster::TicketWindow* window = nullptr) {
  // The token and the exposure are checked before anything slow (the scene) happens.
  if (a.token.empty())
    if (const char* env = std::getenv("FRAMELESS_TOKEN")) a.token = env;
  if (!a.token.empty())
    if (std::string problem = net::token_problem(a.token); !problem.empty())
      throw UserError("--token: " + problem);
  const bool loopback = net::is_loopback_bind(a.bind);
  if (!loopback && a.token.empty() && !a.insecure_no_token)
    throw UserError(fmt::format(
        "--bind {} serves beyond this machine: give a --token (or FRAMELESS_TOKEN), or --insecure-no-token to "
        "serve anyone who can reach the port",
        a.bind));
  if (!loopback && a.token.empty())
    log::warning("serving {} without a token (--insecure-no-token): anyone who can reach the port may connect",
                 a.bind);

  const int threads = resolve_threads(a.threads);
  engine::Engine engine(threads, slots);
  if (window) engine.set_sync_tickets([window] { return window->allocate(); });
  std::unique_ptr<cluster::FrontLink> front_link;  // an MPI job's front: the other ranks' link
  std::atomic<cluster::FrontLink*> link_for_metrics{nullptr};
  net::ServerOptions options;
  options.bind = a.bind;
  options.port = uint16_t(a.port);
  options.web_root = a.web_root;
  options.vendor_root = a.vendor_root;
  options.defaults.mode = a.mode == "sync" ? engine::Mode::sync : engine::Mode::frameless;
  options.defaults.chunk_size = a.chunk_size;
  options.defaults.reshuffle_each_pass = a.chunk_order == "per-pass";
  options.defaults.coarse_while_moving = a.coarse_while_moving;
  options.limits = a.limits;
  options.limits.max_view_memory_bytes = a.max_view_memory_mib << 20;
  options.access.allowed_origins = a.allow_origins;
  options.access.token = a.token;
  options.extra_metrics = [&link_for_metrics] {
    const cluster::FrontLink* link = link_for_metrics.load();
    return link ? link->metrics_text() : std::string();
  };
  // The port first, so a health check (or a client) hears "loading" while a large scene loads
  // and builds on a thread of its own; the URL line comes once the scenes are served.
  net::Server server(engine, options);
  const uint16_t port = server.listen();
  const std::string host = a.bind.find(':') != std::string::npos ? "[" + a.bind + "]" : a.bind;
  std::exception_ptr load_error;
  std::atomic<bool> stopped{false};  // the server stopped (a signal) before the scenes were ready
  std::jthread loader([&] {
    try {
      // Stills go out as PNG files: a server that could not encode them stops with one line
      // before it serves, not at its first still. The codec takes about 0.25 s to open (its
      // libraries' symbols), on a thread of its own beside the scenes' load.
      std::jthread codec_opener([] {
        try {
          image_codec();
        } catch (const UserError&) {
          // image_codec() keeps the reason and says it again below
        }
      });
      SceneCatalog scenes = [&] {
        progress::Display display;  // a large scene's load and build
        return load_scene_catalog(a.scenes, a.overrides);
      }();
      codec_opener.join();
      image_codec();
      const SceneCatalog::Entry first = scenes.first();
      // The first scene's own render size unless told otherwise, within what a View may be.
      net::SessionDefaults defaults = options.defaults;
      defaults.width = a.width ? a.width : std::clamp(first.scene->settings.width, net::kMinSize, net::kMaxWidth);
      defaults.height = a.height ? a.height : std::clamp(first.scene->settings.height, net::kMinSize, net::kMaxHeight);
      const size_t scene_count = scenes.size();
      if (stopped.load()) return;
      // The link first: a View the server makes is then told to every rank from its start.
      if (job) {
        front_link = std::make_unique<cluster::FrontLink>(*job, *window, engine, scenes);
        link_for_metrics.store(front_link.get());
      }
      server.serve_scenes(std::move(scenes), defaults);
      const std::string ranks = job ? fmt::format(" on {} MPI ranks", job->size()) : "";
      fmt::print("frameless: serving \"{}\"{} ({} mode, {}x{}, {} render threads{}; {}, Embree {}, packets of {}) at http://{}:{}/{}\n",
                 first.name, scene_count > 1 ? fmt::format(" and {} more scenes", scene_count - 1) : "", a.mode,
                 defaults.width, defaults.height, engine.total_slots(), ranks, embree::cpu_model(),
                 embree::to_string(embree::isa_in_use()), embree::packet_width(), host, port,
                 a.token.empty() ? "" : "?token=" + a.token);
      std::fflush(stdout);
    } catch (...) {
      load_error = std::current_exception();  // a scene error: one line and exit 2, from the main thread
      server.stop();
    }
  });
  server.run();
  stopped.store(true);
  loader.join();  // a signal during the load waits for it: Embree's build cannot be interrupted
  link_for_metrics.store(nullptr);
  front_link.reset();  // every other rank stops
  if (load_error) std::rethrow_exception(load_error);
  log::info("stopped");
  return 0;
}

// `mpirun -n N frameless serve --mpi ...`: rank 0 serves, every rank renders its share.
int run_mpi(ServeArguments& a) {
  // A session may hold two Views for a moment (a new size or scene is built before the old one
  // goes), each sync View a ticket slot.
  if (a.limits.max_sessions > cluster::TicketWindow::kSlots / 2)
    throw UserError(fmt::format("--mpi: --max-sessions is at most {}", cluster::TicketWindow::kSlots / 2));
  cluster::MpiJob job;
  const int threads = resolve_threads(a.threads);
  const engine::RenderSlots slots = job.share_slots(threads);
  cluster::TicketWindow window(job);  // before the Engines: their threads take tickets from it
  if (!job.front()) return run_replica(a, job, window, slots, threads);
  return run_serve(a, &job, slots, &window);
}

}  // namespace

Action add_serve_command(CLI::App& app) {
  auto a = std::make_shared<ServeArguments>();
  CLI::App* c = app.add_subcommand("serve", "Serve the interactive renderer over HTTP and WebSocket");
  c->add_option("scenes", a->scenes,
                "Scene files (JSON) or folders of them; clients switch among them by name (the file's name "
                "less .json). The built-in default scene when none");
  c->add_option("--port", a->port, "TCP port (0: any free one; the URL line says which)")->check(CLI::Range(0, 65535));
  c->add_option("--bind", a->bind,
                "Address to listen on (127.0.0.1, ::1; any other address needs --token or --insecure-no-token)");
  add_threads_option(c, a->threads);
  c->add_option("--width", a->width, "Default View width (default: the scene's render width)")
      ->check(CLI::Range(net::kMinSize, net::kMaxWidth))
      ->default_str("");
  c->add_option("--height", a->height, "Default View height (default: the scene's render height)")
      ->check(CLI::Range(net::kMinSize, net::kMaxHeight))
      ->default_str("");
  c->add_option("--mode", a->mode, "frameless or sync")->check(CLI::IsMember({"frameless", "sync"}));
  c->add_option("--chunk-size", a->chunk_size,
                "Frameless: pixels per chunk of the Hilbert curve (a power of 4 is a square tile: 64 is 8x8, 256 "
                "16x16); deltas keep 16x16 tiles")
      ->check(CLI::Range(16, 4096));
  c->add_option("--chunk-order", a->chunk_order,
                "Frameless: static (each thread's chunks in one random order forever) or per-pass (a fresh "
                "random order every pass)")
      ->check(CLI::IsMember({"static", "per-pass"}));
  c->add_flag("--coarse-while-moving", a->coarse_while_moving,
              "Frameless: while the camera moves, trace one pixel of each 2x2 block and show it on all four "
              "(passes four times as fast), refining once the camera stands");
  add_shadow_options(c, a->overrides);
  c->add_option("--web-root", a->web_root, "Folder of the browser client");
  c->add_option("--vendor-root", a->vendor_root, "Folder of the npm packages the browser client imports");
  c->add_option("--allow-origin", a->allow_origins,
                "An Origin whose pages may open the WebSocket (repeatable; * for any; default: the server's own)");
  c->add_option("--token", a->token,
                "Clients must present this token (16-256 of A-Za-z0-9._~-; also FRAMELESS_TOKEN)");
  c->add_flag("--insecure-no-token", a->insecure_no_token, "Allow a non-loopback --bind without a token");
  net::ServiceLimits& l = a->limits;
  c->add_option("--max-connections", l.max_connections, "TCP connections at once")->check(CLI::Range(1, 1'000'000));
  c->add_option("--max-connections-per-address", l.max_connections_per_address, "TCP connections from one address")
      ->check(CLI::Range(1, 1'000'000));
  c->add_option("--max-sessions", l.max_sessions, "Sessions (Views) at once")->check(CLI::Range(1, 100'000));
  c->add_option("--max-view-memory", a->max_view_memory_mib, "MiB that all Views may take together")
      ->check(CLI::Range(1, 1 << 24));
  c->add_option("--max-messages-per-second", l.max_messages_per_second, "Messages one client may send a second")
      ->check(CLI::Range(1.0, 1e6));
  c->add_option("--max-message-burst", l.max_message_burst, "Messages one client may send at once")
      ->check(CLI::Range(1.0, 1e7));
  c->add_option("--hello-timeout", l.hello_timeout_seconds, "Seconds a new client has to send its hello")
      ->check(CLI::Range(0.1, 3600.0));
  c->add_flag("--mpi", a->mpi,
              "Run as one rank of an MPI job (mpirun -n N frameless serve --mpi ...): rank 0 serves, every rank "
              "loads the same scenes and renders its share of each View");
  return [c, a] { return c->parsed() ? (a->mpi ? run_mpi(*a) : run_serve(*a)) : -1; };
}

}  // namespace frameless::cmd
