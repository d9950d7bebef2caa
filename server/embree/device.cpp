#include <fmt/format.h>

#include <new>
#include <stdexcept>
#include <string>

#include "embree/handles.h"
#include "embree/isa.h"
#include "util/log.h"

namespace frameless::embree {
namespace {

const char* error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE: return "none";
    case RTC_ERROR_UNKNOWN: return "unknown";
    case RTC_ERROR_INVALID_ARGUMENT: return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION: return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY: return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU: return "unsupported CPU";
    case RTC_ERROR_CANCELLED: return "cancelled";
  }
  return "unrecognized";
}

void on_error(void*, RTCError code, const char* message) {
  // Running out of memory is the user's scene being too big for the machine: the scene
  // builder reports it as the one line of a UserError, so it is not logged twice.
  if (code == RTC_ERROR_OUT_OF_MEMORY) return;
  log::error("embree: {}: {}", error_name(code), message ? message : "");
}

}  // namespace

Device make_device(const char* config) {
  // Every device traces with the process's ISA (isa.h).
  std::string full = device_config();
  if (config && *config) full = full.empty() ? std::string(config) : full + "," + config;
  RTCDevice raw = rtcNewDevice(full.c_str());
  if (!raw) {
    const RTCError error = rtcGetDeviceError(nullptr);
    if (error == RTC_ERROR_OUT_OF_MEMORY) throw std::bad_alloc();  // "frameless: out of memory", as elsewhere
    throw std::runtime_error(fmt::format("embree: cannot create a device: {}", error_name(error)));
  }
  Device device(raw);
  rtcSetDeviceErrorFunction(raw, on_error, nullptr);
  return device;
}

}  // namespace frameless::embree
