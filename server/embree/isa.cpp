#include "embree/isa.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <array>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <new>
#include <stdexcept>

#include "util/user_error.h"

namespace frameless::embree {
namespace {

constexpr std::array kIsas = {Isa::sse2, Isa::sse42, Isa::avx, Isa::avx2, Isa::avx512};

std::mutex request_mutex;
IsaRequest current_request;
bool environment_read = false;  // guarded by request_mutex

// Embree is the judge of what it can run here: a device made with exactly that ISA exists or it
// does not (RTC_ERROR_UNSUPPORTED_CPU). About 0.2 ms a device, once per process.
bool embree_runs(Isa isa) {
  RTCDevice device = rtcNewDevice(fmt::format("isa={}", to_string(isa)).c_str());
  if (!device) {
    // Only "unsupported CPU" is an answer; anything else (out of memory under an address-space
    // limit, say) is the machine's problem, not a missing ISA.
    const RTCError error = rtcGetDeviceError(nullptr);
    if (error == RTC_ERROR_UNSUPPORTED_CPU) return false;
    if (error == RTC_ERROR_OUT_OF_MEMORY) throw std::bad_alloc();
    throw std::runtime_error(fmt::format("embree: cannot create a device (error {})", int(error)));
  }
  rtcReleaseDevice(device);
  return true;
}

const std::vector<Isa>& supported() {
  static const std::vector<Isa> isas = [] {
    std::vector<Isa> v;
    for (Isa isa : kIsas)
      if (embree_runs(isa)) v.push_back(isa);
    return v;
  }();
  return isas;
}

bool supported(Isa isa) {
  for (Isa s : supported())
    if (s == isa) return true;
  return false;
}

std::optional<Isa> from_environment(const char* variable) {
  const char* value = std::getenv(variable);
  if (!value || !*value) return std::nullopt;
  std::optional<Isa> isa = parse_isa(value);
  if (!isa) throw UserError(fmt::format("{}={}: no such ISA; the names are {}", variable, value, isa_names()));
  return isa;
}

}  // namespace

static std::string read_cpu_model();

const char* to_string(Isa isa) {
  switch (isa) {
    case Isa::sse2: return "sse2";
    case Isa::sse42: return "sse4.2";
    case Isa::avx: return "avx";
    case Isa::avx2: return "avx2";
    case Isa::avx512: return "avx512";
  }
  return "?";
}

std::optional<Isa> parse_isa(const std::string& name) {
  for (Isa isa : kIsas)
    if (name == to_string(isa)) return isa;
  if (name == "sse") return Isa::sse2;
  if (name == "avx512skx") return Isa::avx512;
  return std::nullopt;
}

std::string isa_names() {
  std::string names;
  for (Isa isa : kIsas) names += (names.empty() ? "" : ", ") + std::string(to_string(isa));
  return names;
}

std::vector<Isa> cpu_isas() { return supported(); }

Isa cpu_isa() {
  const std::vector<Isa>& isas = supported();
  return isas.empty() ? Isa::sse2 : isas.back();
}

std::string cpu_model() {
  static const std::string model = read_cpu_model();
  return model;
}

static std::string read_cpu_model() {
  // A virtual machine may name only the vendor's line ("AMD EPYC"): family and model say which.
  std::ifstream in("/proc/cpuinfo");
  std::string line, name = "unknown CPU", family, model;
  auto value = [&] {
    const size_t colon = line.find(':');
    std::string v = colon == std::string::npos ? "" : line.substr(colon + 1);
    v.erase(0, v.find_first_not_of(" \t"));
    return v;
  };
  while (std::getline(in, line) && !line.empty()) {
    if (line.rfind("model name", 0) == 0) name = value();
    else if (line.rfind("cpu family", 0) == 0) family = value();
    else if (line.rfind("model", 0) == 0 && line.find(':') < line.find("name")) model = value();
  }
  if (family.empty()) return name;
  return fmt::format("{} (family {} model {})", name, family, model);
}

void check_runs_here(const IsaRequest& request, const std::string& source) {
  for (std::optional<Isa> isa : {request.exact, request.at_most})
    if (isa && !supported(*isa))
      throw UserError(fmt::format("{}: this CPU ({}) cannot run Embree's {} kernels; it runs up to {}", source, cpu_model(),
                                  to_string(*isa), to_string(cpu_isa())));
}

void request_isa(const IsaRequest& request, const std::string& source) {
  check_runs_here(request, source);
  std::lock_guard lock(request_mutex);
  environment_read = true;  // what the command line says wins
  current_request = request;
}

IsaRequest requested_isa() {
  std::lock_guard lock(request_mutex);
  if (!environment_read) {
    IsaRequest request;
    request.exact = from_environment("FRAMELESS_ISA");
    request.at_most = from_environment("FRAMELESS_MAX_ISA");
    check_runs_here(request, request.exact ? "FRAMELESS_ISA" : "FRAMELESS_MAX_ISA");
    current_request = request;
    environment_read = true;
  }
  return current_request;
}

Isa isa_in_use() {
  const IsaRequest request = requested_isa();
  if (request.exact) return *request.exact;
  const Isa best = cpu_isa();
  return request.at_most && *request.at_most < best ? *request.at_most : best;
}

std::string device_config() {
  const IsaRequest request = requested_isa();
  if (request.exact) return fmt::format("isa={}", to_string(*request.exact));
  if (request.at_most) return fmt::format("max_isa={}", to_string(*request.at_most));
  return "";
}

}  // namespace frameless::embree
