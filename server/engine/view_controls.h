#pragma once
// What steers a View, written by any thread and read by the render threads without blocking
// them: the camera (a mailbox), the render settings, the scene clock. Every change bumps a
// version (so a scheduler knows its picture is out of date) and wakes resting render threads.

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "engine/camera_mailbox.h"
#include "engine/work_signal.h"
#include "scene/scene_state.h"
#include "render/packet_tracer.h"

namespace frameless::engine {

struct ViewSettings {
  float blend_alpha = 1.0f;  // (0, 1]: pixel = alpha sample + (1 - alpha) pixel; 1 replaces
  bool jitter = false;       // frameless only: 4 sub-pixel positions, 2 traced per visit
  bool shadows = true;
  Shading shading = Shading::full;
  float camera_pickup_fraction = 0.02f;  // (0, 1]: of a thread's pixels between camera pickups
  // Frameless only: on a camera change, warp what is rendered into the new view at once (the
  // render cache of Walter et al. 1999) while the threads trace the new view.
  bool reproject = true;
  // Per volume of the scene (SceneState): NaN keeps the scene file's isovalue.
  std::array<float, kMaxVolumes> isovalues = SceneState().isovalues;

  std::string to_string() const;
};

class ViewControls {
 public:
  // clock_start: the scene clock's reading now (an MPI rank's replica starts at the front's).
  ViewControls(const CameraState& camera, const ViewSettings& settings, float clock_start = 0.0f);

  // A View made by an Engine wakes the Engine's resting threads on every change.
  void set_signal(WorkSignal* signal) { signal_.store(signal, std::memory_order_release); }
  // Wakes resting render threads for work that is not a change of these controls (an MPI
  // replica's next sync frame).
  void wake() { changed(); }

  void set_camera(const CameraState& camera);
  CameraState camera(uint64_t* version = nullptr) const { return camera_.load(version); }
  uint64_t camera_version() const { return camera_.version(); }
  // The camera of a recent camera version (its low 32 bits, as the point cache keeps them), or
  // nothing when it is older than the last kCamerasKept cameras. Takes a mutex: for readers off
  // the render threads (geometry in deltas).
  std::optional<CameraSpec> camera_at(uint32_t version) const;
  static constexpr size_t kCamerasKept = 64;

  void set_settings(const ViewSettings& settings);
  ViewSettings settings() const;
  uint64_t settings_version() const { return settings_version_.load(std::memory_order_acquire); }

  // The scene's clock, which places dynamic objects: seconds since the View was made, unless
  // pinned to one time (tests, a paused animation).
  void pin_scene_time(float seconds);
  void unpin_scene_time();
  float scene_time() const;
  // The pinned time, or NaN while the clock runs.
  float pinned_scene_time() const { return pinned_time_.load(std::memory_order_relaxed); }
  // Seconds since the View was made, on the wall clock.
  float seconds() const {
    return std::chrono::duration<float>(std::chrono::steady_clock::now() - epoch_).count();
  }

 private:
  void changed();

  CameraMailbox camera_;
  // The last cameras and their versions, a ring; writers are serialized by the mutex, so the
  // version a camera will get is known before it is stored.
  mutable std::mutex history_mutex_;
  struct PastCamera {
    uint64_t version = 0;
    CameraSpec spec;
  };
  std::vector<PastCamera> history_;
  size_t history_next_ = 0;
  std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();
  std::atomic<float> pinned_time_{NAN};
  std::atomic<float> alpha_{1.0f}, pickup_fraction_{0.02f};
  std::atomic<bool> jitter_{false}, shadows_{true}, reproject_{true};
  std::atomic<Shading> shading_{Shading::full};
  std::array<std::atomic<float>, kMaxVolumes> isovalues_;
  std::atomic<uint64_t> settings_version_{0};
  std::atomic<WorkSignal*> signal_{nullptr};
};

}  // namespace frameless::engine
