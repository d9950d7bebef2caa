#pragma once
// Which instruction set Embree traces with, for the whole process. Debian's Embree 3.13.5 holds
// kernels for SSE2, SSE4.2, AVX, AVX2 and AVX-512 and picks the best the CPU has; a user (or a
// test run) may cap it (`--max-isa`, FRAMELESS_MAX_ISA) or name it exactly (`--isa`,
// FRAMELESS_ISA), which becomes `max_isa=` / `isa=` in every device's config. A name Embree
// does not know, or an ISA this CPU lacks, is the user's error: Embree itself would fall back to
// SSE silently for an unknown name and abort for a missing ISA.
//
// Everything the project decides per ISA reads it from here: the sphere-group kernels' code path
// and the packet width (packet_width.h).

#include <optional>
#include <string>
#include <vector>

namespace frameless::embree {

// In ascending order: each includes the ones before it.
enum class Isa { sse2, sse42, avx, avx2, avx512 };

const char* to_string(Isa isa);
// "sse2", "sse4.2", "avx", "avx2", "avx512" (Embree's own names; "sse" and "avx512skx" too).
std::optional<Isa> parse_isa(const std::string& name);
// The names parse_isa takes, for messages.
std::string isa_names();

// The best of Embree's kernels this CPU can run, from its CPUID feature bits as Embree reads them.
Isa cpu_isa();
// Every ISA this CPU can run, lowest first: the test runs' dimension.
std::vector<Isa> cpu_isas();
// The CPU's model name (/proc/cpuinfo), for figures and logs.
std::string cpu_model();

struct IsaRequest {
  std::optional<Isa> exact;    // isa=
  std::optional<Isa> at_most;  // max_isa=
};

// Sets the process's request before any device is made; throws UserError naming `source` (the
// option or variable it came from) when this CPU cannot run it. Overrides the environment.
void request_isa(const IsaRequest& request, const std::string& source);
// The request: request_isa's, else FRAMELESS_ISA and FRAMELESS_MAX_ISA as first read (so a test
// binary run with them traces with that ISA); throws UserError on a bad value there.
IsaRequest requested_isa();
// Throws UserError naming `source` when this CPU cannot run the request's ISAs.
void check_runs_here(const IsaRequest& request, const std::string& source);

// The ISA Embree's devices trace with under the request: the exact one, else the lower of the
// cap and the CPU's best.
Isa isa_in_use();
// The config string for rtcNewDevice: "" or "isa=avx2" / "max_isa=sse4.2".
std::string device_config();

}  // namespace frameless::embree
