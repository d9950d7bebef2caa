#pragma once
// RAII over Embree's reference-counted C handles: each wrapper owns one reference and releases
// it when destroyed. Move-only, so ownership is always plain to see.

#include <embree3/rtcore.h>

#include <utility>

namespace frameless::embree {

template <typename Handle, void (*Release)(Handle)>
class Owned {
 public:
  Owned() = default;
  explicit Owned(Handle handle) : handle_(handle) {}
  Owned(const Owned&) = delete;
  Owned& operator=(const Owned&) = delete;
  Owned(Owned&& other) noexcept : handle_(std::exchange(other.handle_, nullptr)) {}
  Owned& operator=(Owned&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, nullptr);
    }
    return *this;
  }
  ~Owned() { reset(); }

  Handle get() const { return handle_; }
  explicit operator bool() const { return handle_ != nullptr; }
  void reset() {
    if (handle_) Release(handle_);
    handle_ = nullptr;
  }

 private:
  Handle handle_ = nullptr;
};

using Device = Owned<RTCDevice, rtcReleaseDevice>;
using Scene = Owned<RTCScene, rtcReleaseScene>;
using Geometry = Owned<RTCGeometry, rtcReleaseGeometry>;

// A device whose errors go to the logger. Throws std::runtime_error if Embree cannot start
// (an unsupported CPU, say): that is an environment problem, not the user's input.
Device make_device(const char* config = "");

}  // namespace frameless::embree
