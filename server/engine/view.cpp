#include "engine/view.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <thread>

#include "util/check.h"

namespace frameless::engine {
namespace {

float luminance(glm::vec3 c) { return 0.2126f * c.x + 0.7152f * c.y + 0.0722f * c.z; }

}  // namespace

const char* to_string(Mode mode) { return mode == Mode::frameless ? "frameless" : "sync"; }

std::string ViewSettings::to_string() const {
  return fmt::format("ViewSettings{{alpha={}, jitter={}, shadows={}, shading={}, pickup={}}}", blend_alpha, jitter,
                     shadows, frameless::to_string(shading), camera_pickup_fraction);
}

View::View(std::shared_ptr<const Scene> scene, const ViewConfig& config, int threads)
    : scene_(std::move(scene)),
      mode_(config.mode),
      layout_(ChunkLayout::make(config.width, config.height, config.chunk_size)),
      camera_(config.camera),
      workers_(static_cast<size_t>(threads)) {
  FRAMELESS_CHECK(threads > 0);
  FRAMELESS_CHECK(!find_camera_problem(config.camera.spec));
  set_settings(config.settings);
  const size_t n = size_t(config.width) * size_t(config.height);
  slot_.resize(n);
  size_t slots = n;
  int side = 1;
  while (side * side < config.chunk_size) side *= 2;
  if (side * side == config.chunk_size && side > 1) {
    tile_side_ = side;
    tiles_x_display_ = (config.width + side - 1) / side;
    const int tiles_y = (config.height + side - 1) / side;
    slots = size_t(tiles_x_display_) * size_t(tiles_y) * size_t(side) * size_t(side);
    for (int y = 0; y < config.height; ++y)
      for (int x = 0; x < config.width; ++x)
        slot_[size_t(y) * size_t(config.width) + size_t(x)] =
            uint32_t(((y / side) * tiles_x_display_ + x / side) * side * side + (y % side) * side + x % side);
  } else {
    for (size_t i = 0; i < n; ++i) slot_[i] = uint32_t(i);
  }
  for (auto& buffer : display_) buffer = std::vector<std::atomic<uint32_t>>(slots);
  chunk_version_ = std::make_unique<std::atomic<uint64_t>[]>(layout_.chunks.size());
  chunk_camera_ = std::make_unique<std::atomic<uint32_t>[]>(layout_.chunks.size());

  if (mode_ == Mode::frameless) {
    std::vector<ThreadChunks> parts = partition_chunks(layout_, threads, config.seed);
    for (size_t t = 0; t < parts.size(); ++t) {
      Worker& w = workers_[t];
      w.pixels.reserve(parts[t].pixel_count);
      for (uint32_t c : parts[t].chunks) {
        w.span_chunk.push_back(c);
        w.span_begin.push_back(uint32_t(w.pixels.size()));
        const Chunk& chunk = layout_.chunks[c];
        w.pixels.insert(w.pixels.end(), layout_.order.begin() + chunk.begin,
                        layout_.order.begin() + chunk.begin + chunk.size);
      }
      w.span_begin.push_back(uint32_t(w.pixels.size()));
      w.state.resize(w.pixels.size());
      w.slots.reserve(w.pixels.size());
      for (uint32_t p : w.pixels) w.slots.push_back(slot_[p]);
    }
  } else {
    tiles_x_ = uint32_t((config.width + kTileWidth - 1) / kTileWidth);
    uint32_t tiles_y = uint32_t((config.height + kTileHeight - 1) / kTileHeight);
    jobs_ = make_jobs(tiles_x_ * tiles_y, threads);
    frame_camera_ = config.camera;
    frame_camera_object_.emplace(frame_camera_.spec, config.width, config.height);
    frame_settings_ = config.settings;
    frame_time_ = 0.0f;
  }
}

size_t View::memory_bytes(const ViewConfig& config) {
  const size_t n = size_t(config.width) * size_t(config.height);
  // slot_, both display buffers and the curve order, for every mode; frameless threads add each
  // pixel's index, display slot and state. Tile padding and chunk tables are within 5%.
  size_t per_pixel = sizeof(uint32_t) * 4;
  if (config.mode == Mode::frameless) per_pixel += sizeof(uint32_t) * 2 + sizeof(PixelState);
  return n * per_pixel + n * per_pixel / 20 + 64 * 1024;
}

float View::scene_time() const {
  float pinned = pinned_time_.load(std::memory_order_relaxed);
  if (!std::isnan(pinned)) return pinned;
  return std::chrono::duration<float>(std::chrono::steady_clock::now() - epoch_).count();
}

void View::set_settings(const ViewSettings& s) {
  FRAMELESS_CHECK(s.blend_alpha > 0.0f && s.blend_alpha <= 1.0f);
  FRAMELESS_CHECK(s.camera_pickup_fraction > 0.0f && s.camera_pickup_fraction <= 1.0f);
  alpha_.store(s.blend_alpha, std::memory_order_relaxed);
  jitter_.store(s.jitter, std::memory_order_relaxed);
  shadows_.store(s.shadows, std::memory_order_relaxed);
  shading_.store(s.shading, std::memory_order_relaxed);
  pickup_fraction_.store(s.camera_pickup_fraction, std::memory_order_relaxed);
}

ViewSettings View::settings() const {
  return {alpha_.load(std::memory_order_relaxed), jitter_.load(std::memory_order_relaxed),
          shadows_.load(std::memory_order_relaxed), shading_.load(std::memory_order_relaxed),
          pickup_fraction_.load(std::memory_order_relaxed)};
}

std::vector<uint32_t> View::read_image() const {
  std::vector<uint32_t> image(slot_.size());
  for (int attempt = 0;; ++attempt) {
    uint64_t frame = frames_completed_.load(std::memory_order_acquire);
    const auto& buffer = display_[front_.load(std::memory_order_acquire)];
    for (size_t i = 0; i < image.size(); ++i) image[i] = buffer[slot_[i]].load(std::memory_order_relaxed);
    // As a sequence lock's reader: once a frame is finished the buffer just read becomes the
    // next frame's back buffer, so the copy is whole only if no frame finished meanwhile.
    std::atomic_thread_fence(std::memory_order_acquire);
    if (mode_ == Mode::frameless || attempt == 3 || frames_completed_.load(std::memory_order_relaxed) == frame)
      return image;
  }
}

void View::read_row(int x, int y, int count, uint32_t* out) const {
  const auto& buffer = display_[front_.load(std::memory_order_acquire)];
  const size_t base = size_t(y) * size_t(width()) + size_t(x);
  for (int i = 0; i < count; ++i) out[i] = buffer[slot_[base + size_t(i)]].load(std::memory_order_relaxed);
}

void View::read_tile(int tx, int ty, int w, int h, uint32_t* out) const {
  FRAMELESS_CHECK(tile_side_ > 0);
  const auto& buffer = display_[front_.load(std::memory_order_acquire)];
  const size_t base = size_t(ty * tiles_x_display_ + tx) * size_t(tile_side_) * size_t(tile_side_);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      *out++ = buffer[base + size_t(y * tile_side_ + x)].load(std::memory_order_relaxed);
}

ViewStats View::stats() const {
  ViewStats s;
  for (const Worker& w : workers_) {
    uint64_t p = w.pixels_done.load(std::memory_order_relaxed);
    s.pixels += p;
    s.thread_pixels.push_back(p);
    s.rays.primary += w.primary.load(std::memory_order_relaxed);
    s.rays.shadow += w.shadow.load(std::memory_order_relaxed);
    s.rays.secondary += w.secondary.load(std::memory_order_relaxed);
    s.busy_seconds += double(w.busy_nanoseconds.load(std::memory_order_relaxed)) * 1e-9;
  }
  s.frames = frames_completed_.load(std::memory_order_relaxed);
  return s;
}

void View::publish(Worker& w, const RayCounts& rays, uint64_t pixels) {
  w.pixels_done.fetch_add(pixels, std::memory_order_relaxed);
  w.primary.fetch_add(rays.primary, std::memory_order_relaxed);
  w.shadow.fetch_add(rays.shadow, std::memory_order_relaxed);
  w.secondary.fetch_add(rays.secondary, std::memory_order_relaxed);
}

uint64_t View::render_quantum(int thread, uint32_t max_pixels) {
  return mode_ == Mode::frameless ? render_frameless(thread, max_pixels) : render_sync(thread);
}

uint64_t View::render_frameless(int thread, uint32_t max_pixels) {
  Worker& w = workers_[size_t(thread)];
  if (w.pixels.empty()) return 0;
  // Pick up the newest camera and settings once per quantum (section 2.2).
  if (uint64_t v = camera_.version(); v != w.camera_version) {
    w.camera_state = camera_.load();
    w.camera.emplace(w.camera_state.spec, width(), height());
    w.camera_version = v;
  }
  const ViewSettings s = settings();
  const uint32_t budget = std::min<uint32_t>(
      max_pixels, std::max<uint32_t>(64, uint32_t(std::ceil(s.camera_pickup_fraction * float(w.pixels.size())))));
  const float alpha = s.blend_alpha;
  const float now = std::chrono::duration<float>(std::chrono::steady_clock::now() - epoch_).count();
  const float time = scene_time();
  const WhittedTracer tracer(*scene_, s.shadows);
  const PacketTracer packets(*scene_, tracer);
  const Camera& camera = *w.camera;
  const int W = width();
  auto& display = display_[0];

  SampleContext context;
  context.time = time;
  Ray ray[kPacketSize];
  PrimarySample sample[kPacketSize];
  uint32_t done = 0;
  bool span_touched = false;
  auto close_span = [&] {
    uint32_t chunk = w.span_chunk[w.span];
    chunk_camera_[chunk].store(w.camera_state.sequence, std::memory_order_relaxed);
    chunk_version_[chunk].fetch_add(1, std::memory_order_release);
    span_touched = false;
  };

  while (done < budget) {
    const size_t span_end = w.span_begin[w.span + 1];
    const size_t group = std::min<size_t>(s.jitter ? kPacketSize / 2 : kPacketSize, span_end - w.cursor);
    int rays_in_packet = 0;
    for (size_t k = 0; k < group; ++k) {
      uint32_t p = w.pixels[w.cursor + k];
      float x = float(p % uint32_t(W)), y = float(p / uint32_t(W));
      if (s.jitter) {
        int first = (w.state[w.cursor + k].visits & 1) ? 1 : 0;  // pairs {0, 3}, then {1, 2}
        for (int j : {first, 3 - first})
          ray[rays_in_packet++] = camera.ray(x + kJitterPositions[j][0], y + kJitterPositions[j][1]);
      } else {
        ray[rays_in_packet++] = camera.ray(x + 0.5f, y + 0.5f);
      }
    }
    const PixelState& first_state = w.state[w.cursor];
    context.random.reseed(w.pixels[w.cursor], first_state.visits);
    packets.trace(ray, rays_in_packet, s.shading, sample, context);
    for (size_t k = 0; k < group; ++k) {
      PixelState& ps = w.state[w.cursor + k];
      glm::vec3 value;
      if (s.jitter) {
        const PrimarySample& a = sample[2 * k];
        const PrimarySample& b = sample[2 * k + 1];
        int first = (ps.visits & 1) ? 1 : 0;
        ps.sub[first] = a.color;
        ps.sub[3 - first] = b.color;
        if (ps.visits == 0) ps.sub[1] = a.color, ps.sub[2] = b.color;  // no black half on the first visit
        value = (ps.sub[0] + ps.sub[1] + ps.sub[2] + ps.sub[3]) * 0.25f;
        ps.depth = a.depth;
        ps.object = a.object;
      } else {
        value = sample[k].color;
        ps.depth = sample[k].depth;
        ps.object = sample[k].object;
      }
      if (ps.visits == 0 || alpha >= 1.0f) {
        ps.variance = 0.0f;
        ps.mean = value;
      } else {
        float d = luminance(value) - luminance(ps.mean);
        ps.mean = alpha * value + (1.0f - alpha) * ps.mean;
        ps.variance = (1.0f - alpha) * (ps.variance + alpha * d * d);
      }
      ps.last_update = now;
      ++ps.visits;
      display[w.slots[w.cursor + k]].store(pack_rgba8(ps.mean), std::memory_order_relaxed);
    }
    w.cursor += group;
    done += uint32_t(group);
    span_touched = true;
    if (w.cursor == span_end) {
      close_span();
      if (++w.span + 1 == w.span_begin.size()) w.span = 0, w.cursor = 0;  // a pass is complete
    }
  }
  if (span_touched) close_span();
  publish(w, context.counts, done);
  return done;
}

uint64_t View::render_sync(int thread) {
  Worker& w = workers_[size_t(thread)];
  const int W = width(), H = height();
  uint64_t rendered = 0;
  for (;;) {
    // Look before taking a ticket, so threads waiting for the frame's last job do not keep
    // bumping the shared counter.
    if ((work_.load(std::memory_order_relaxed) & 0xffffffffu) >= jobs_.size()) return rendered;
    uint64_t ticket = work_.fetch_add(1, std::memory_order_acq_rel);
    uint64_t frame = ticket >> 32;
    uint32_t index = uint32_t(ticket & 0xffffffffu);
    if (index >= jobs_.size()) return rendered;
    auto start = std::chrono::steady_clock::now();
    const WhittedTracer tracer(*scene_, frame_settings_.shadows);
    const PacketTracer packets(*scene_, tracer);
    const Camera& camera = *frame_camera_object_;
    auto& back = display_[(frame + 1) & 1];  // front is frame & 1 once frame - 1 finished
    SampleContext context;
    context.time = frame_time_;
    uint64_t pixels = 0;
    Ray ray[kPacketSize];
    PrimarySample sample[kPacketSize];
    const Job& job = jobs_[index];
    for (uint32_t t = job.first_tile; t < job.first_tile + job.tile_count; ++t) {
      int x0 = int(t % tiles_x_) * kTileWidth, y0 = int(t / tiles_x_) * kTileHeight;
      for (int y = y0; y < std::min(y0 + kTileHeight, H); ++y) {
        for (int x = x0; x < std::min(x0 + kTileWidth, W); x += kPacketSize) {
          int count = std::min(kPacketSize, std::min(x0 + kTileWidth, W) - x);
          for (int k = 0; k < count; ++k) ray[k] = camera.ray(float(x + k) + 0.5f, float(y) + 0.5f);
          context.random.reseed(uint64_t(y) * uint64_t(W) + uint64_t(x), frame);
          packets.trace(ray, count, frame_settings_.shading, sample, context);
          for (int k = 0; k < count; ++k)
            back[slot_[size_t(y) * size_t(W) + size_t(x + k)]].store(pack_rgba8(sample[k].color),
                                                                    std::memory_order_relaxed);
          pixels += uint64_t(count);
        }
      }
    }
    w.busy_nanoseconds.fetch_add(
        uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count()),
        std::memory_order_relaxed);
    publish(w, context.counts, pixels);
    rendered += pixels;
    if (jobs_done_.fetch_add(1, std::memory_order_acq_rel) + 1 == jobs_.size()) {
      finish_frame(frame);
      return rendered;  // back to the Engine between frames, so pause() and other Views get their turn
    }
  }
}

void View::finish_frame(uint64_t frame) {
  // Every job of `frame` is done and none of the next is out: this thread alone touches the
  // frame state now. Show the finished buffer, then start the next frame with the newest camera.
  front_.store(int((frame + 1) & 1), std::memory_order_release);
  const uint32_t sequence = frame_camera_.sequence;
  for (size_t c = 0; c < layout_.chunks.size(); ++c) {
    chunk_camera_[c].store(sequence, std::memory_order_relaxed);
    chunk_version_[c].fetch_add(1, std::memory_order_release);
  }
  frames_completed_.fetch_add(1, std::memory_order_release);
  frame_camera_ = camera_.load();
  frame_camera_object_.emplace(frame_camera_.spec, width(), height());
  frame_settings_ = settings();
  frame_time_ = scene_time();
  jobs_done_.store(0, std::memory_order_relaxed);
  work_.store((frame + 1) << 32, std::memory_order_release);
}

}  // namespace frameless::engine
