#pragma once
// Still images: every pixel of one camera, traced by a pool of threads that take rows from a
// shared counter, eight pixels of a row to a packet. The interactive engines (engine/) trace
// through the same PacketTracer, so their pictures of a still camera equal this one.

#include <glm/vec2.hpp>

#include <atomic>

#include "image/image.h"
#include "render/packet_tracer.h"
#include "scene/scene_state.h"
#include "render/whitted.h"
#include "scene/scene.h"

namespace frameless {

// Shared with whoever waits for a still: rows finished so far (for a progress bar), and a way to
// stop it early (a client that went away).
struct StillProgress {
  std::atomic<int> rows_done{0};
  std::atomic<bool> cancel{false};
};

struct StillSettings {
  int width = 512;
  int height = 512;
  int samples_per_pixel = 1;  // 1: the pixel centre; more: a deterministic R2 point set
  int threads = 1;
  Shading shading = Shading::full;
  bool shadows = true;
  SceneState state;  // the scene time (where dynamic objects are) and the volumes' isovalues
  StillProgress* progress = nullptr;  // optional; when cancelled, the image is incomplete
  bool channels = false;  // also keep the linear radiance, depth, normal and object of each pixel
};

struct StillResult {
  Image image;              // what a display shows: the mean of the clamped samples
  PixelChannels channels;   // when asked for (StillSettings::channels)
  RayCounts rays;
  double seconds = 0.0;
  bool cancelled = false;
};

StillResult render_still(const Scene& scene, const CameraSpec& camera, const StillSettings& settings);

// Sub-pixel position of sample i of n in [0,1)^2: the centre for n = 1, else the R2 sequence
// (Roberts 2018), which fills the square evenly for any n.
glm::vec2 sample_position(int i, int n);

}  // namespace frameless
