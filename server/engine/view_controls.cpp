#include "engine/view_controls.h"

#include <fmt/format.h>

#include "util/check.h"

namespace frameless::engine {

std::string ViewSettings::to_string() const {
  return fmt::format("ViewSettings{{alpha={}, jitter={}, shadows={}, shading={}, pickup={}, reproject={}}}",
                     blend_alpha, jitter, shadows, frameless::to_string(shading), camera_pickup_fraction, reproject);
}

ViewControls::ViewControls(const CameraState& camera, const ViewSettings& settings, float clock_start)
    : camera_(camera),
      epoch_(std::chrono::steady_clock::now() -
             std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<float>(clock_start))) {
  history_.push_back({camera_.version(), camera.spec});
  set_settings(settings);
}

void ViewControls::changed() {
  if (WorkSignal* signal = signal_.load(std::memory_order_acquire)) signal->notify();
}

void ViewControls::set_camera(const CameraState& camera) {
  {
    // In the history before any render thread can trace with it: a store adds 2 to the version.
    std::lock_guard lock(history_mutex_);
    PastCamera past{camera_.version() + 2, camera.spec};
    if (history_.size() < kCamerasKept) {
      history_.push_back(past);
    } else {
      history_[history_next_] = past;
      history_next_ = (history_next_ + 1) % kCamerasKept;
    }
    camera_.store(camera);
  }
  changed();
}

std::optional<CameraSpec> ViewControls::camera_at(uint32_t version) const {
  std::lock_guard lock(history_mutex_);
  for (const PastCamera& past : history_)
    if (uint32_t(past.version) == version) return past.spec;
  return std::nullopt;
}

void ViewControls::set_settings(const ViewSettings& s) {
  FRAMELESS_CHECK(s.blend_alpha > 0.0f && s.blend_alpha <= 1.0f);
  FRAMELESS_CHECK(s.camera_pickup_fraction > 0.0f && s.camera_pickup_fraction <= 1.0f);
  alpha_.store(s.blend_alpha, std::memory_order_relaxed);
  jitter_.store(s.jitter, std::memory_order_relaxed);
  shadows_.store(s.shadows, std::memory_order_relaxed);
  shading_.store(s.shading, std::memory_order_relaxed);
  pickup_fraction_.store(s.camera_pickup_fraction, std::memory_order_relaxed);
  reproject_.store(s.reproject, std::memory_order_relaxed);
  for (size_t i = 0; i < kMaxVolumes; ++i) isovalues_[i].store(s.isovalues[i], std::memory_order_relaxed);
  settings_version_.fetch_add(1, std::memory_order_release);
  changed();
}

ViewSettings ViewControls::settings() const {
  ViewSettings s;
  s.blend_alpha = alpha_.load(std::memory_order_relaxed);
  s.jitter = jitter_.load(std::memory_order_relaxed);
  s.shadows = shadows_.load(std::memory_order_relaxed);
  s.shading = shading_.load(std::memory_order_relaxed);
  s.camera_pickup_fraction = pickup_fraction_.load(std::memory_order_relaxed);
  s.reproject = reproject_.load(std::memory_order_relaxed);
  for (size_t i = 0; i < kMaxVolumes; ++i) s.isovalues[i] = isovalues_[i].load(std::memory_order_relaxed);
  return s;
}

void ViewControls::pin_scene_time(float seconds) {
  pinned_time_.store(seconds, std::memory_order_relaxed);
  settings_version_.fetch_add(1, std::memory_order_release);  // the picture is out of date
  changed();
}

void ViewControls::unpin_scene_time() {
  pinned_time_.store(NAN, std::memory_order_relaxed);
  settings_version_.fetch_add(1, std::memory_order_release);
  changed();
}

float ViewControls::scene_time() const {
  float pinned = pinned_time_.load(std::memory_order_relaxed);
  return std::isnan(pinned) ? seconds() : pinned;
}

}  // namespace frameless::engine
