// frameless: the interactive ray-tracing server's command line (render, serve, bench).

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cstdio>
#include <new>
#include <vector>

#include "cmd/commands.h"
#include "util/log.h"
#include "util/user_error.h"

int main(int argc, char** argv) {
  using namespace frameless;
  CLI::App app{"frameless: an interactive ray tracer after Parker et al., \"Interactive Ray Tracing\" (1999)"};
  app.require_subcommand(1);
  std::vector<cmd::Action> actions = {cmd::add_render_command(app), cmd::add_bench_command(app),
                                       cmd::add_serve_command(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kUserErrorExitCode;
  }
  try {
    for (const cmd::Action& action : actions) {
      int code = action();
      if (code >= 0) return code;
    }
    return kUserErrorExitCode;
  } catch (const UserError& e) {
    std::fprintf(stderr, "frameless: %s\n", e.what());
    return kUserErrorExitCode;
  } catch (const std::bad_alloc&) {
    // Past the scene budget's estimates: the machine itself has no more memory to give.
    std::fprintf(stderr, "frameless: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    log::error("{}", e.what());
    return 1;
  }
}
