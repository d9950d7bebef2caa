#include "engine/frameless_scheduler.h"

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>

#include "util/check.h"

namespace frameless::engine {
namespace {

// PixelState::object_of for a jitter position not sampled since the history started over.
constexpr uint32_t kNotSeen = UINT32_MAX - 1;

float luminance(glm::vec3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

}  // namespace

uint32_t passes_to_converge(const ViewSettings& s) {
  uint32_t passes = s.jitter ? 2 : 1;
  if (s.blend_alpha < 1.0f) {
    const double k = std::ceil(std::log(1.0 / 1024.0) / std::log(1.0 - double(s.blend_alpha)));
    passes = std::max(passes, uint32_t(k) + (s.jitter ? 2u : 1u));
  }
  return passes;
}

size_t FramelessScheduler::bytes_per_pixel() {
  return sizeof(uint32_t) * 3 + sizeof(PixelState) + sizeof(JitterSamples) + PointCache::kBytesPerPixel + Reprojector::kBytesPerPixel +
         SamplePriority::kBytesPerPixel;
}

FramelessScheduler::FramelessScheduler(const RenderTarget& target, int threads, uint64_t seed,
                                       bool rest_when_converged, int first_local, int local_count,
                                       bool reshuffle_each_pass, bool coarse_while_moving)
    : Scheduler(threads),
      target_(target),
      rest_when_converged_(rest_when_converged),
      reshuffle_each_pass_(reshuffle_each_pass),
      coarse_while_moving_(coarse_while_moving),
      workers_(size_t(threads)),
      points_(size_t(target.layout.width) * size_t(target.layout.height)),
      reprojector_(target.layout.width, target.layout.height),
      priority_(target.layout.width, target.layout.height) {
  reprojected_version_.store(target.controls.camera_version(), std::memory_order_relaxed);
  FRAMELESS_CHECK(target.layout.width < 65536 && target.layout.height < 65536);  // Worker::coords
  std::vector<ThreadChunks> parts = partition_chunks(target.layout, threads, seed);
  if (local_count < 0) local_count = threads;
  for (size_t t = 0; t < parts.size(); ++t) {
    if (int(t) < first_local || int(t) >= first_local + local_count) continue;  // another rank's
    Worker& w = workers_[t];
    w.pixels.reserve(parts[t].pixel_count);
    for (uint32_t c : parts[t].chunks) {
      w.span_chunk.push_back(c);
      w.span_begin.push_back(uint32_t(w.pixels.size()));
      const Chunk& chunk = target.layout.chunks[c];
      w.pixels.insert(w.pixels.end(), target.layout.order.begin() + chunk.begin,
                      target.layout.order.begin() + chunk.begin + chunk.size);
    }
    w.span_begin.push_back(uint32_t(w.pixels.size()));
    w.span_oldest.assign(w.span_chunk.size(), 0);
    w.span_published.assign(w.span_chunk.size(), 0);
    for (uint32_t s = 0; s < w.span_chunk.size(); ++s) w.visit.push_back(s);
    w.order_random.reseed(seed, t + 1);
    w.state.resize(w.pixels.size());
    w.jitter.resize(w.pixels.size());
    w.slots.reserve(w.pixels.size());
    w.coords.reserve(w.pixels.size());
    const uint32_t width = uint32_t(target.layout.width);
    for (uint32_t p : w.pixels) {
      w.slots.push_back(target.framebuffer.slot(p));
      w.coords.push_back(p % width | (p / width) << 16);
    }
  }
}

bool FramelessScheduler::resting(int thread) const {
  const Worker& w = workers_[size_t(thread)];
  return w.pixels.empty() ||
         (w.resting.load(std::memory_order_relaxed) && w.camera_version == target_.controls.camera_version() &&
          w.settings_version == target_.controls.settings_version());
}

void FramelessScheduler::reproject_if_first(uint64_t camera_version, int thread) {
  // Camera versions only grow: a thread still on an older camera never warps back to it.
  if (reprojected_version_.load(std::memory_order_relaxed) >= camera_version) return;
  std::unique_lock lock(warp_mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  const auto start = std::chrono::steady_clock::now();
  if (!warp_pacer_.may_warp(start)) return;
  uint64_t seen = reprojected_version_.load(std::memory_order_relaxed);
  if (seen >= camera_version || !reprojected_version_.compare_exchange_strong(seen, camera_version)) return;
  const Worker& w = workers_[size_t(thread)];
  uint64_t written = reprojector_.warp(points_, target_.framebuffer, *w.camera, uint32_t(camera_version));
  warp_pacer_.warped(start, std::chrono::steady_clock::now());
  const uint32_t sequence = w.camera_state.sequence;
  for (uint32_t c = 0; c < target_.framebuffer.chunk_count(); ++c) target_.framebuffer.publish_chunk(c, sequence, sequence);
  counters(thread).reprojected.fetch_add(written, std::memory_order_relaxed);
}

uint64_t FramelessScheduler::render_quantum(int thread, uint32_t max_pixels) {
  Worker& w = workers_[size_t(thread)];
  if (w.pixels.empty()) return 0;
  const ViewControls& controls = target_.controls;
  // Pick up the newest camera and settings once per quantum (section 2.2).
  const uint64_t settings_version = controls.settings_version();
  bool camera_changed = false;
  if (uint64_t v = controls.camera_version(); v != w.camera_version) {
    // The version of exactly this camera: the point cache records it beside each sample.
    w.camera_state = controls.camera(&v);
    w.camera.emplace(w.camera_state.spec, target_.layout.width, target_.layout.height);
    w.camera_version = v;
    w.pixels_with_camera = 0;
    camera_changed = true;
  }
  if (camera_changed || settings_version != w.settings_version || !target_.scene.dynamic.empty() ||
      !rest_when_converged_) {
    w.settings_version = settings_version;
    w.unchanged_pixels = 0;
    if (reshuffle_each_pass_ || coarse_while_moving_) w.counting_from_boundary = false;
    w.resting.store(false, std::memory_order_relaxed);
  }
  const ViewSettings s = controls.settings();
  if (w.unchanged_pixels >= uint64_t(passes_to_converge(s)) * w.pixels.size()) {
    // Converged: every pixel was traced with this camera since it last changed. A chunk whose
    // pass was split across the change (its first part traced again at the end) was published
    // with the older camera as its oldest; it says the truth now, so clients' oldest-camera
    // figures end on the camera shown.
    if (!w.resting.load(std::memory_order_relaxed))
      for (size_t span = 0; span < w.span_chunk.size(); ++span)
        if (w.span_published[span] != w.camera_state.sequence) {
          w.span_oldest[span] = w.span_published[span] = w.camera_state.sequence;
          target_.framebuffer.publish_chunk(w.span_chunk[span], w.camera_state.sequence, w.camera_state.sequence);
        }
    w.resting.store(true, std::memory_order_relaxed);  // converged: the picture cannot change
    return 0;
  }
  if (s.reproject) reproject_if_first(w.camera_version, thread);

  const uint64_t to_converge = uint64_t(passes_to_converge(s)) * w.pixels.size() - w.unchanged_pixels;
  const uint32_t budget = uint32_t(std::min<uint64_t>(
      to_converge, std::min<uint32_t>(max_pixels, std::max<uint32_t>(64, uint32_t(std::ceil(
                                                                        s.camera_pickup_fraction * float(w.pixels.size())))))));
  const float alpha = s.blend_alpha;
  const float now = controls.seconds();
  const WhittedTracer tracer(target_.scene, s.shadows);
  const PacketTracer packets(target_.scene, tracer);
  const Camera& camera = *w.camera;
  const glm::vec3 eye = camera.spec().eye;
  const int W = target_.layout.width;
  Framebuffer& fb = target_.framebuffer;
  // A sample shows the same surface as the pixel's history when it hit the same object within
  // about a pixel's footprint of the same point.
  const float footprint = 2.0f * std::tan(glm::radians(camera.spec().fov_degrees) * 0.5f) / float(target_.layout.height);
  const uint32_t sequence = w.camera_state.sequence;

  const bool moving_objects = !target_.scene.dynamic.empty();
  // Alpha 1 without jitter (the default): a sample replaces its pixel, so no history is tested.
  const bool replace_only = alpha >= 1.0f && !s.jitter;
  SampleContext context;
  context.state.time = controls.scene_time();
  context.state.isovalues = s.isovalues;
  Ray ray[kPacketSize];
  PrimarySample sample[kPacketSize];
  // Traces the pixels at positions pos[0..group) of this thread's visit order, as one packet.
  // hot_sweep: they were traced because they were hot; those that did not change cool.
  auto trace_group = [&](const uint32_t* pos, size_t group, bool hot_sweep) {
    int rays_in_packet = 0;
    float xs[kPacketSize], ys[kPacketSize];
    for (size_t k = 0; k < group; ++k) {
      const uint32_t xy = w.coords[pos[k]];
      const float x = float(xy & 0xffffu), y = float(xy >> 16);
      if (s.jitter) {
        int first = (w.state[pos[k]].visits & 1) ? 1 : 0;  // pairs {0, 3}, then {1, 2}
        for (int j : {first, 3 - first}) {
          xs[rays_in_packet] = x + kJitterPositions[j][0];
          ys[rays_in_packet++] = y + kJitterPositions[j][1];
        }
      } else {
        xs[rays_in_packet] = x + 0.5f;
        ys[rays_in_packet++] = y + 0.5f;
      }
    }
    camera.rays(xs, ys, rays_in_packet, ray);
    // The point cache's lines arrive while Embree traces the packet.
    for (size_t k = 0; k < group; ++k) points_.prefetch_for_store(w.pixels[pos[k]]);
    context.random.reseed(w.pixels[pos[0]], w.state[pos[0]].visits);
    packets.trace(ray, rays_in_packet, s.shading, sample, context);
    for (size_t k = 0; k < group; ++k) {
      PixelState& ps = w.state[pos[k]];
      const uint32_t pixel = w.pixels[pos[k]];
      const size_t r = s.jitter ? 2 * k : k;  // the ray whose hit stands for the pixel
      const PrimarySample& hit = sample[r];
      const bool background = hit.object == UINT32_MAX;
      const glm::vec3 point = background ? ray[r].direction : eye + hit.depth * ray[r].direction;
      // What the pixel showed, for priority sampling only (no packing per pixel elsewhere).
      const uint32_t old_rgba = moving_objects ? pack_rgba8(ps.mean) : 0, old_object = ps.object;
      ps.depth = hit.depth;
      ps.object = hit.object;
      if (replace_only) {
        // Each sample replaces the pixel: its history is this one sample, with nothing to
        // compare it with (the same state the full path leaves, so a later blend starts right).
        ps.visits = 0;
        ps.object_of[1] = kNotSeen;
        ps.point[0] = point;
        ps.object_of[0] = hit.object;
        ps.variance = 0.0f;
        ps.mean = hit.color;
      } else {
        const int first = (ps.visits & 1) ? 1 : 0;  // the jitter pair traced: {0, 3}, or {1, 2}
        // Motion-aware history: start over where the pixel now shows another surface.
        const float tolerance = background ? 2.0f * footprint : 1.5f * footprint * hit.depth;
        const int pair = s.jitter ? first : 0;
        const glm::vec3 moved = point - ps.point[pair];
        if (ps.visits > 0 && ps.object_of[pair] != kNotSeen &&
            (hit.object != ps.object_of[pair] || glm::dot(moved, moved) > tolerance * tolerance))
          ps.visits = 0;
        if (ps.visits == 0) ps.object_of[1 - pair] = kNotSeen;  // the other position's history is gone too
        ps.point[pair] = point;
        ps.object_of[pair] = hit.object;
        glm::vec3 value;
        if (s.jitter) {
          const PrimarySample& a = sample[2 * k];
          const PrimarySample& b = sample[2 * k + 1];
          glm::vec3* sub = w.jitter[pos[k]].sub;
          sub[first] = a.color;
          sub[3 - first] = b.color;
          if (ps.visits == 0) sub[1 - first] = a.color, sub[2 + first] = b.color;  // no black half on a first visit
          value = (sub[0] + sub[1] + sub[2] + sub[3]) * 0.25f;
        } else {
          value = hit.color;
        }
        if (ps.visits == 0 || alpha >= 1.0f) {
          ps.variance = 0.0f;
          ps.mean = value;
        } else {
          float d = luminance(value) - luminance(ps.mean);
          ps.mean = alpha * value + (1.0f - alpha) * ps.mean;
          ps.variance = (1.0f - alpha) * (ps.variance + alpha * d * d);
        }
      }
      ps.last_update = now;
      ++ps.visits;
      const uint32_t rgba = pack_rgba8(ps.mean);
      // Priority sampling: a pixel that changed under the same camera (a moving object, its
      // shadow or reflection) is hot.
      if (moving_objects && ps.traces > 0 && points_.camera(pixel) == uint32_t(w.camera_version) &&
          SamplePriority::changed(old_rgba, old_object, rgba, hit.object))
        priority_.mark(pixel);
      else if (hot_sweep)
        priority_.cool(pixel);
      ++ps.traces;
      points_.store(pixel, point, background ? PointCache::kBackground : PointCache::kSurface, rgba,
                    uint32_t(w.camera_version));
      fb.store_release(w.slots[pos[k]], rgba);
    }
  };

  uint32_t done = 0;
  uint32_t done_before_boundary = 0;  // of done, traced before the pass boundary counting started at
  bool span_touched = false;
  auto close_span = [&](bool whole) {
    const uint32_t oldest = std::min(w.pass_oldest, whole ? w.pass_oldest : w.span_oldest[w.span]);
    fb.publish_chunk(w.span_chunk[w.span], oldest, sequence);
    w.span_published[w.span] = oldest;
    if (whole) w.span_oldest[w.span] = w.pass_oldest;
    span_touched = false;
  };
  if (w.cursor == w.span_begin[w.span]) w.pass_oldest = sequence;
  w.pass_oldest = std::min(w.pass_oldest, sequence);

  uint32_t pos[kPacketSize];
  const size_t packet_pixels = size_t(s.jitter ? packets.width() / 2 : packets.width());
  // Coarse while the camera has not stood for a quarter pass (one coarse pass): only the pixel
  // at the even corner of each 2x2 block is traced, and shown (with its sample) on all four.
  const bool coarse = coarse_while_moving_ && w.pixels_with_camera < w.pixels.size() / 4;
  const uint32_t H = uint32_t(target_.layout.height);
  auto splat = [&](const uint32_t* at, size_t group) {
    for (size_t k = 0; k < group; ++k) {
      const uint32_t p = w.pixels[at[k]], x = p % uint32_t(W), y = p / uint32_t(W);
      const uint32_t rgba = fb.load(0, w.slots[at[k]]);
      glm::vec3 point;
      uint32_t kind = 0, sample = 0;
      points_.load(p, point, kind, sample);
      const uint32_t camera_version = points_.camera(p);
      for (auto [dx, dy] : {std::pair{1u, 0u}, {0u, 1u}, {1u, 1u}}) {
        if (x + dx >= uint32_t(W) || y + dy >= H) continue;
        const uint32_t q = (y + dy) * uint32_t(W) + x + dx;  // in the same square chunk: this thread's
        points_.store(q, point, kind, sample, camera_version);
        fb.store_release(fb.slot(q), rgba);
      }
    }
  };
  uint32_t walked = 0;  // coarse: pixels passed over, so a quantum ends even where none is traced
  while (done < budget && walked < budget * 4) {
    const size_t span_end = w.span_begin[w.span + 1];
    size_t group = 0;
    if (coarse) {
      size_t c = w.cursor;
      for (; c < span_end && group < packet_pixels; ++c) {
        const uint32_t p = w.pixels[c];
        if ((p % uint32_t(W)) % 2 == 0 && (p / uint32_t(W)) % 2 == 0) pos[group++] = uint32_t(c);
      }
      walked += uint32_t(c - w.cursor);
      if (group) trace_group(pos, group, false), splat(pos, group);
      w.cursor = c;
    } else {
      group = std::min<size_t>(packet_pixels, span_end - w.cursor);
      for (size_t k = 0; k < group; ++k) pos[k] = uint32_t(w.cursor + k);
      trace_group(pos, group, false);
      w.cursor += group;
    }
    done += uint32_t(group);
    span_touched = true;
    if (w.cursor == span_end) {
      close_span(true);
      if (++w.visit_index == w.visit.size()) {  // a pass is complete
        w.visit_index = 0;
        if (reshuffle_each_pass_)  // Fisher-Yates with the thread's own generator
          for (size_t i = w.visit.size(); i > 1; --i) std::swap(w.visit[i - 1], w.visit[w.order_random.next() % i]);
        if (!w.counting_from_boundary && !coarse) {
          w.counting_from_boundary = true;
          w.unchanged_pixels = 0;
          done_before_boundary = done;
        }
      }
      w.span = w.visit[w.visit_index];
      w.cursor = w.span_begin[w.span];
      w.pass_oldest = sequence;
    }
  }
  if (span_touched) close_span(false);

  // The hot sweep (sample_priority.h): as many pixels again, only hot ones, walking at most
  // once around this thread's pixels per quantum; each span it touched is published as it is
  // left. Only in a scene with moving objects (elsewhere nothing changes under a still camera
  // but convergence, which the pass paces), and only once the camera stood for a whole pass:
  // then what is not hot is done, and only a moving edge could change it (and marks it first).
  // While the camera moves every pixel ages, and the motion benchmark measured any share of
  // time taken from the pass for hot pixels as worse (orbit with client warping, RMS p50
  // 6.15-6.76 against 5.44-5.68).
  uint32_t hot_done = 0;
  if (moving_objects && w.pixels_with_camera >= w.pixels.size()) {
    size_t walked = 0, group = 0;
    size_t hot_span = SIZE_MAX;
    auto publish_hot_span = [&] {
      if (hot_span == SIZE_MAX) return;
      uint32_t oldest = w.span_oldest[hot_span];
      if (hot_span == w.span) oldest = std::min(oldest, w.pass_oldest);
      fb.publish_chunk(w.span_chunk[hot_span], std::min(oldest, sequence), sequence);
      w.span_published[hot_span] = std::min(oldest, sequence);
    };
    auto flush = [&] {
      if (group == 0) return;
      trace_group(pos, group, true);
      hot_done += uint32_t(group);
      group = 0;
    };
    while (walked < w.pixels.size() && hot_done + group < budget) {
      const size_t at = w.hot_cursor;
      if (++w.hot_cursor == w.pixels.size()) w.hot_cursor = 0;
      ++walked;
      if (!priority_.hot(w.pixels[at])) continue;
      const size_t span = size_t(std::upper_bound(w.span_begin.begin(), w.span_begin.end(), uint32_t(at)) -
                                 w.span_begin.begin()) - 1;
      if (span != hot_span) {  // a packet never mixes spans: each is published after its pixels
        flush();
        publish_hot_span();
        hot_span = span;
      }
      pos[group++] = uint32_t(at);
      if (group == packet_pixels) flush();
    }
    flush();
    publish_hot_span();
  }
  // Coarse traces never count toward convergence: every pixel must be traced itself.
  if (w.counting_from_boundary && !coarse) w.unchanged_pixels += done - done_before_boundary;
  w.pixels_with_camera += done;
  count(thread, context.counts, done + hot_done);
  counters(thread).prioritized.fetch_add(hot_done, std::memory_order_relaxed);
  return done;
}

}  // namespace frameless::engine
