#include "cmd/machine_options.h"

#include <fmt/format.h>

#include "embree/isa.h"
#include "embree/packet_width.h"
#include "util/user_error.h"

namespace frameless::cmd {
namespace {

embree::Isa parse_or_throw(const std::string& option, const std::string& name) {
  std::optional<embree::Isa> isa = embree::parse_isa(name);
  if (!isa) throw UserError(fmt::format("{} {}: no such ISA; the names are {}", option, name, embree::isa_names()));
  return *isa;
}

}  // namespace

void add_machine_options(CLI::App* command, MachineOptions& options) {
  const std::string names = embree::isa_names();
  command->add_option("--isa", options.isa, "Trace with exactly this Embree ISA (" + names + "; FRAMELESS_ISA)")
      ->group("Machine");
  command->add_option("--max-isa", options.max_isa, "Trace with at most this Embree ISA (FRAMELESS_MAX_ISA)")
      ->group("Machine");
  command->add_option("--packet-width", options.packet_width,
                      "Rays per Embree packet: 4, 8 or 16 (FRAMELESS_PACKET_WIDTH; default: measured at start)")
      ->group("Machine");
}

void apply_machine_options(const MachineOptions& options) {
  embree::IsaRequest request = embree::requested_isa();  // the environment's, checked
  std::string source;
  if (!options.isa.empty()) request.exact = parse_or_throw("--isa", options.isa), source = "--isa " + options.isa;
  if (!options.max_isa.empty()) {
    request.at_most = parse_or_throw("--max-isa", options.max_isa);
    if (source.empty()) source = "--max-isa " + options.max_isa;
  }
  embree::check_runs_here(request, source.empty() ? "FRAMELESS_ISA" : source);  // before the two are compared
  if (request.exact && request.at_most && *request.exact > *request.at_most)
    throw UserError(fmt::format("--isa {} is above --max-isa {}", embree::to_string(*request.exact),
                                embree::to_string(*request.at_most)));
  if (!source.empty()) embree::request_isa(request, source);
  if (options.packet_width) embree::request_packet_width(options.packet_width, "--packet-width");
  embree::packet_width_choice();
}

std::string machine_line() {
  std::string isas;
  for (embree::Isa isa : embree::cpu_isas()) isas += (isas.empty() ? "" : ", ") + std::string(embree::to_string(isa));
  return fmt::format("frameless {} on {}: Embree {} (this CPU runs {}), packets of {}", FRAMELESS_VERSION,
                     embree::cpu_model(), embree::to_string(embree::isa_in_use()), isas,
                     embree::packet_width_choice().to_string());
}

}  // namespace frameless::cmd
