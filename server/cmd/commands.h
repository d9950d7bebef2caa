#pragma once
// The subcommands of `frameless`. Each registers its options on the CLI11 app and returns the
// action to run once the command line has parsed.

#include <CLI/CLI.hpp>
#include <functional>

namespace frameless::cmd {

using Action = std::function<int()>;

Action add_render_command(CLI::App& app);
Action add_bench_command(CLI::App& app);
Action add_serve_command(CLI::App& app);

}  // namespace frameless::cmd
