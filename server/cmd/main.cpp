// frameless: the interactive ray-tracing server's command line (render, serve, bench).

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <sys/prctl.h>

#include <algorithm>
#include <cstdio>
#include <new>
#include <string>
#include <vector>

#include "cmd/commands.h"
#include "cmd/machine_options.h"
#include "util/log.h"
#include "util/spelling.h"
#include "util/user_error.h"

namespace {

std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates) {
  std::string n = frameless::nearest_word(word, candidates, std::max<size_t>(2, word.size() / 3));
  return n.empty() ? "" : " (did you mean " + n + "?)";
}

// Parse errors as one line in our voice, with a suggestion for a mistyped command or option.
int parse_failure(const CLI::App& app, const CLI::ParseError& e, int argc, char** argv) {
  std::vector<std::string> commands;
  for (const CLI::App* sub : app.get_subcommands({})) commands.push_back(sub->get_name());
  const CLI::App* chosen = nullptr;
  for (const CLI::App* sub : app.get_subcommands({}))
    if (sub->parsed()) chosen = sub;
  std::string message = e.what();
  if (!chosen && argc > 1 && argv[1][0] != '-') {
    std::string list;
    for (const std::string& c : commands) list += (list.empty() ? "" : ", ") + c;
    message = "no command '" + std::string(argv[1]) + "'" + did_you_mean(argv[1], commands) + "; the commands are " + list;
  } else if (dynamic_cast<const CLI::ExtrasError*>(&e) && chosen) {
    std::vector<std::string> options;
    for (const CLI::Option* o : chosen->get_options())
      for (const std::string& name : o->get_lnames()) options.push_back("--" + name);
    message.clear();
    for (int i = 1; i < argc; ++i) {
      std::string arg = argv[i];
      if (arg.rfind("--", 0) != 0) continue;
      std::string name = arg.substr(0, arg.find('='));
      if (std::find(options.begin(), options.end(), name) != options.end()) continue;
      message += (message.empty() ? "" : "; ") + ("unknown option " + name) + did_you_mean(name, options);
    }
    if (message.empty()) message = e.what();
  }
  std::fprintf(stderr, "frameless: %s\nRun 'frameless%s --help' for the options.\n", message.c_str(),
               chosen ? (" " + chosen->get_name()).c_str() : "");
  return frameless::kUserErrorExitCode;
}

// No transparent huge pages for this process. Embree asks for them (madvise) on every block it
// allocates, 1.09 GB of them for the crack's BVH, 655 MB touched; on a virtual machine like the
// one this was measured on a fresh huge page costs the host's work too, about 11 ms each (1 GB
// touched in 7.1-7.5 s against 0.44-0.54 s in 4 KiB pages), so the crack's build took 9.2-11.4 s
// with them and 1.8-2.1 s without; rendering it read 1.5-3% slower without, within the
// machine's noise (five alternated pairs each of eyelight and full shading).
void ask_for_small_pages() { prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0); }

}  // namespace

int main(int argc, char** argv) {
  using namespace frameless;
  ask_for_small_pages();
  CLI::App app{"frameless: an interactive ray tracer after Parker et al., \"Interactive Ray Tracing\" (1999)"};
  app.require_subcommand(1);
  app.option_defaults()->always_capture_default();  // --help shows every default
  std::vector<cmd::Action> actions = {cmd::add_render_command(app), cmd::add_bench_command(app),
                                       cmd::add_serve_command(app)};
  cmd::MachineOptions machine;
  for (CLI::App* command : app.get_subcommands({})) cmd::add_machine_options(command, machine);
  // What the binary runs on: the CPU, Embree's ISA and the packet width, under the environment's
  // FRAMELESS_ISA / FRAMELESS_MAX_ISA / FRAMELESS_PACKET_WIDTH.
  app.set_version_flag("--version", [] {
    try {
      return cmd::machine_line();
    } catch (const UserError& e) {
      return std::string("frameless " FRAMELESS_VERSION ": ") + e.what();
    }
  });
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return parse_failure(app, e, argc, argv);
  }
  try {
    cmd::apply_machine_options(machine);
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
