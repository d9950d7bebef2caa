#include "cluster/front_link.h"

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "util/log.h"

namespace frameless::cluster {
namespace {

constexpr size_t kControlInFlight = 32;
constexpr size_t kMaxBatchBytes = size_t(64) << 20;

bool same_pinned(float a, float b) { return (std::isnan(a) && std::isnan(b)) || a == b; }

}  // namespace

FrontLink::FrontLink(MpiJob& job, TicketWindow& window, engine::Engine& engine, const SceneCatalog& scenes)
    : job_(job), window_(window), engine_(engine), ranks_(size_t(job.size())) {
  for (const SceneCatalog::Entry& e : scenes.entries()) scenes_.emplace_back(e.name, e.scene);
  for (int r = 1; r < job.size(); ++r)
    ranks_[size_t(r)].sends = std::make_unique<SendQueue>(r, kTagControl, kControlInFlight);
  thread_ = std::thread([this] { run(); });
}

FrontLink::~FrontLink() {
  quit_.store(true);
  thread_.join();
  ControlMessage stop;
  stop.op = ControlOp::stop;
  for (int r = 1; r < job_.size(); ++r) {
    SendQueue& q = *ranks_[size_t(r)].sends;
    q.room();
    q.post(encode_control(stop));
    if (!q.drain(5.0)) log::warning("rank {} did not take the stop message", r);
  }
}

std::string FrontLink::metrics_text() const {
  std::string out;
  auto metric = [&](const char* name, const char* type, const char* help, uint64_t value) {
    out += fmt::format("# HELP {} {}\n# TYPE {} {}\n{} {}\n", name, help, name, type, name, value);
  };
  metric("frameless_mpi_ranks", "gauge", "Ranks of the MPI job (serve --mpi).", uint64_t(job_.size()));
  metric("frameless_mpi_batches_received_total", "counter", "Batches of pixels the other ranks sent.",
         counters_.batches.load(std::memory_order_relaxed));
  metric("frameless_mpi_bytes_received_total", "counter", "Bytes of those batches.",
         counters_.batch_bytes.load(std::memory_order_relaxed));
  metric("frameless_mpi_pixels_received_total", "counter", "Pixels the other ranks rendered and the front showed.",
         counters_.remote_pixels.load(std::memory_order_relaxed));
  metric("frameless_mpi_batches_dropped_total", "counter", "Batches the front could not use (a View gone, a bad batch).",
         counters_.dropped_batches.load(std::memory_order_relaxed));
  metric("frameless_mpi_control_rounds_total", "counter", "Rounds in which the front told the ranks of changes.",
         counters_.control_rounds.load(std::memory_order_relaxed));
  return out;
}

std::shared_ptr<engine::View> FrontLink::find(uint64_t id) const {
  for (const Tracked& t : views_)
    if (t.id == id) return t.view.lock();
  return nullptr;
}

void FrontLink::run() {
  pthread_setname_np(pthread_self(), "mpi-front-link");
  while (!quit_.load(std::memory_order_relaxed)) {
    bool busy = track_views();
    busy |= tell_frames();
    busy |= tell_ranks();
    busy |= receive_batches();
    if (!busy) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

bool FrontLink::track_views() {
  const std::vector<std::shared_ptr<engine::View>> now = engine_.views();
  bool changed = false;
  // Views gone from the Engine: every rank drops its replica.
  for (auto it = views_.begin(); it != views_.end();) {
    const bool present = std::any_of(now.begin(), now.end(), [&](const auto& v) { return v.get() == it->identity; });
    if (present && !it->view.expired()) {
      ++it;
      continue;
    }
    ControlMessage m;
    m.op = ControlOp::remove;
    m.view = it->id;
    const std::string text = encode_control(m);
    for (int r = 1; r < job_.size(); ++r) {
      ranks_[size_t(r)].told.erase(it->id);
      ranks_[size_t(r)].sends->post(text);  // never dropped: the replica's memory depends on it
    }
    if (it->sync) releasing_slots_[it->id] = it->ticket_slot;
    it = views_.erase(it);
    changed = true;
  }
  // New Views: every rank makes a replica of the same configuration and partition.
  for (const std::shared_ptr<engine::View>& v : now) {
    if (std::any_of(views_.begin(), views_.end(), [&](const Tracked& t) { return t.identity == v.get(); })) continue;
    auto scene = std::find_if(scenes_.begin(), scenes_.end(), [&](const auto& s) { return s.second.get() == &v->scene(); });
    if (scene == scenes_.end()) continue;  // not a served scene (none such today)
    Tracked t{next_id_++, v, v.get()};
    ControlMessage m;
    m.op = ControlOp::view;
    m.view = t.id;
    m.scene_index = uint32_t(scene - scenes_.begin());
    m.scene_name = scene->first;
    Told told;
    told.settings_version = v->settings_version();
    m.config = v->config();
    m.config.settings = v->settings();
    m.config.camera = v->camera(&told.camera_version);
    m.camera_version = told.camera_version;
    m.config.clock_start = v->clock_seconds();
    told.pinned = v->pinned_scene_time();
    if (!std::isnan(told.pinned)) m.pinned_time = told.pinned;
    if (v->mode() == engine::Mode::sync) {
      t.sync = true;
      t.ticket_slot = m.ticket_slot = TicketWindow::slot_of(*v->config().sync_cluster.tickets);
      window_.announce(t.ticket_slot);
    }
    const std::string text = encode_control(m);
    for (int r = 1; r < job_.size(); ++r) {
      ranks_[size_t(r)].told[t.id] = told;
      ranks_[size_t(r)].sends->post(text);
    }
    views_.push_back(t);
    changed = true;
  }
  if (changed) counters_.control_rounds.fetch_add(1, std::memory_order_relaxed);
  return changed;
}

bool FrontLink::tell_ranks() {
  bool sent = false;
  for (int r = 1; r < job_.size(); ++r) {
    Rank& rank = ranks_[size_t(r)];
    for (const Tracked& t : views_) {
      if (!rank.sends->room()) break;  // this rank is behind: it gets the latest state later
      std::shared_ptr<engine::View> v = t.view.lock();
      if (!v) continue;
      Told& told = rank.told[t.id];
      uint64_t camera_version = 0;
      const engine::CameraState camera = v->camera(&camera_version);
      if (camera_version != told.camera_version) {
        ControlMessage m;
        m.op = ControlOp::camera;
        m.view = t.id;
        m.config.camera = camera;
        m.camera_version = camera_version;
        rank.sends->post(encode_control(m));
        told.camera_version = camera_version;
        sent = true;
      }
      // The version first: a change after it is read is sent again next time.
      const uint64_t settings_version = v->settings_version();
      if (settings_version != told.settings_version && rank.sends->room()) {
        ControlMessage m;
        m.op = ControlOp::settings;
        m.view = t.id;
        m.config.settings = v->settings();
        rank.sends->post(encode_control(m));
        told.settings_version = settings_version;
        sent = true;
      }
      const float pinned = v->pinned_scene_time();
      if (!same_pinned(pinned, told.pinned) && rank.sends->room()) {
        ControlMessage m;
        m.op = ControlOp::clock;
        m.view = t.id;
        if (!std::isnan(pinned)) m.pinned_time = pinned;
        rank.sends->post(encode_control(m));
        told.pinned = pinned;
        sent = true;
      }
    }
  }
  if (sent) counters_.control_rounds.fetch_add(1, std::memory_order_relaxed);
  return sent;
}

bool FrontLink::tell_frames() {
  bool sent = false;
  for (Tracked& t : views_) {
    if (!t.sync) continue;
    std::shared_ptr<engine::View> v = t.view.lock();
    if (!v) continue;
    const engine::SyncFrame f = v->current_sync_frame();
    if (t.told_frame != UINT64_MAX && f.frame <= t.told_frame) continue;
    ControlMessage m;
    m.op = ControlOp::frame;
    m.view = t.id;
    m.frame = f.frame;
    m.frame_time = f.time;
    m.config.camera = f.camera;
    m.camera_version = f.camera_version;
    m.config.settings = f.settings;
    const std::string text = encode_control(m);
    // Never held back: every rank needs each frame's state to render the jobs it takes.
    for (int r = 1; r < job_.size(); ++r) ranks_[size_t(r)].sends->post(text);
    t.told_frame = f.frame;
    sent = true;
  }
  return sent;
}

bool FrontLink::receive_batches() {
  bool received = false;
  for (int i = 0; i < 64; ++i) {
    int waiting = 0;
    MPI_Status status;
    MPI_Iprobe(MPI_ANY_SOURCE, kTagBatch, MPI_COMM_WORLD, &waiting, &status);
    if (!waiting) break;
    int bytes = 0;
    MPI_Get_count(&status, MPI_BYTE, &bytes);
    receive_buffer_.resize(size_t(std::max(bytes, 0)));
    MPI_Recv(receive_buffer_.data(), bytes, MPI_BYTE, status.MPI_SOURCE, kTagBatch, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    received = true;
    counters_.batches.fetch_add(1, std::memory_order_relaxed);
    counters_.batch_bytes.fetch_add(uint64_t(bytes), std::memory_order_relaxed);
    try {
      if (size_t(bytes) > kMaxBatchBytes) throw WireError("batch: too large");
      const std::span<const uint8_t> in(receive_buffer_.data(), size_t(bytes));
      switch (batch_kind(in)) {
        case BatchKind::chunks: apply(decode_chunk_batch(in)); break;
        case BatchKind::job: apply(decode_job_batch(in)); break;
        case BatchKind::removed: apply(decode_removed_batch(in)); break;
      }
    } catch (const WireError& e) {
      if (counters_.dropped_batches.fetch_add(1) == 0)
        log::error("a batch from rank {} was dropped: {}", status.MPI_SOURCE, e.what());
    }
  }
  return received;
}

void FrontLink::apply(const ChunkBatch& batch) {
  std::shared_ptr<engine::View> v = find(batch.view);
  if (!v || v->mode() != engine::Mode::frameless) return;  // removed meanwhile
  const engine::ChunkLayout& layout = v->layout();
  for (const ChunkBatch::Chunk& c : batch.chunks)
    if (c.index >= layout.chunks.size() || c.pixels.size() != layout.chunks[c.index].size)
      throw WireError("batch: a chunk that is not the View's");
  uint64_t pixels = 0;
  for (const ChunkBatch::Chunk& c : batch.chunks) {
    const engine::Chunk& chunk = layout.chunks[c.index];
    for (uint32_t i = 0; i < chunk.size; ++i) {
      const WirePixel& p = c.pixels[i];
      v->store_remote_pixel(layout.order[chunk.begin + i], p.display, glm::vec3(p.point[0], p.point[1], p.point[2]),
                            p.kind, p.sample, p.camera);
    }
    v->publish_remote_chunk(c.index, c.oldest_camera, c.newest_camera);
    pixels += chunk.size;
  }
  v->add_remote_work(batch.work.pixels, {batch.work.primary, batch.work.shadow, batch.work.secondary});
  counters_.remote_pixels.fetch_add(pixels, std::memory_order_relaxed);
}

void FrontLink::apply(const JobBatch& batch) {
  std::shared_ptr<engine::View> v = find(batch.view);
  if (!v || v->mode() != engine::Mode::sync) return;
  v->add_remote_work(batch.work.pixels, {batch.work.primary, batch.work.shadow, batch.work.secondary});
  if (!v->remote_job_done(batch.frame, batch.job, batch.pixels))
    counters_.dropped_batches.fetch_add(1, std::memory_order_relaxed);
  else
    counters_.remote_pixels.fetch_add(batch.pixels.size(), std::memory_order_relaxed);
}

void FrontLink::apply(const RemovedBatch& batch) {
  auto it = releasing_slots_.find(batch.view);
  if (it == releasing_slots_.end()) return;  // a frameless View: nothing waits for it
  window_.acknowledged(it->second);
  // Every rank acknowledges once; the window frees the slot after the last.
  if (++removal_acks_[batch.view] == job_.size() - 1) {
    removal_acks_.erase(batch.view);
    releasing_slots_.erase(it);
  }
}

}  // namespace frameless::cluster
