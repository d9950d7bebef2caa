#pragma once
// The options every subcommand takes for what the process runs on: Embree's ISA (--isa,
// --max-isa) and the packet width (--packet-width). They win over FRAMELESS_ISA,
// FRAMELESS_MAX_ISA and FRAMELESS_PACKET_WIDTH.

#include <CLI/CLI.hpp>
#include <string>

namespace frameless::cmd {

struct MachineOptions {
  std::string isa;      // "": the environment's, else the CPU's best
  std::string max_isa;
  int packet_width = 0;  // 0: the environment's, else measured
};

void add_machine_options(CLI::App* command, MachineOptions& options);

// Sets the process's ISA and packet width from the options (then the environment), and makes
// the packet width's choice now, before any render thread or client asks. Throws UserError.
void apply_machine_options(const MachineOptions& options);

// "frameless 0.1.0 on AMD EPYC 7B13: Embree avx2 (of sse2, sse4.2, avx, avx2), packets of 8 (...)":
// --version, and the first line `serve` logs.
std::string machine_line();

}  // namespace frameless::cmd
