#include "cluster/replica_link.h"

#include <chrono>
#include <thread>

#include "util/log.h"

namespace frameless::cluster {
namespace {

constexpr size_t kBatchesInFlight = 4;
constexpr size_t kBatchBytes = size_t(1) << 20;
constexpr size_t kVersionsKept = engine::ViewControls::kCamerasKept;
// As the delta streams' own poll (net/delta_stream.h: 8 ms), in finer steps.
constexpr std::chrono::milliseconds kScanInterval{2};

engine::ViewSettings replica_settings(engine::ViewSettings s) {
  s.reproject = false;  // the front warps, from every rank's samples
  return s;
}

}  // namespace

ReplicaLink::ReplicaLink(MpiJob& job, TicketWindow& window, engine::Engine& engine, const SceneCatalog& scenes)
    : job_(job), window_(window), engine_(engine), scenes_(scenes), sends_(0, kTagBatch, kBatchesInFlight) {}

ReplicaLink::~ReplicaLink() {
  for (auto& [id, r] : replicas_) engine_.remove_view(r.view);
}

void ReplicaLink::run(const std::atomic<bool>& stop_requested) {
  auto next_scan = std::chrono::steady_clock::now();
  while (!stopped_ && !stop_requested.load(std::memory_order_relaxed)) {
    bool busy = receive_control();
    busy |= send_jobs();  // a sync job at once: the frame waits for it
    // Chunks at most every kScanInterval: a chunk's latest pixels are what is sent, so scanning
    // more often only adds batches (and takes a core from the render threads).
    if (std::chrono::steady_clock::now() >= next_scan) {
      next_scan = std::chrono::steady_clock::now() + kScanInterval;
      send_chunks();
    }
    if (!busy) std::this_thread::sleep_for(std::chrono::microseconds(250));
  }
  sends_.drain(2.0);
}

bool ReplicaLink::receive_control() {
  bool received = false;
  for (int i = 0; i < 64 && !stopped_; ++i) {
    int waiting = 0;
    MPI_Status status;
    MPI_Iprobe(0, kTagControl, MPI_COMM_WORLD, &waiting, &status);
    if (!waiting) break;
    int bytes = 0;
    MPI_Get_count(&status, MPI_BYTE, &bytes);
    receive_buffer_.resize(size_t(std::max(bytes, 0)));
    MPI_Recv(receive_buffer_.data(), bytes, MPI_BYTE, 0, kTagControl, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
    received = true;
    try {
      apply(decode_control(std::string_view(receive_buffer_.data(), receive_buffer_.size())));
    } catch (const WireError& e) {
      log::error("rank {}: a control message was dropped: {}", job_.rank(), e.what());
    }
  }
  return received;
}

void ReplicaLink::remember_camera(Replica& r, uint64_t front_version) {
  if (r.versions.size() == kVersionsKept) r.versions.erase(r.versions.begin());
  r.versions.emplace_back(uint32_t(r.view->camera_version()), uint32_t(front_version));
}

uint32_t ReplicaLink::front_version(const Replica& r, uint32_t local) const {
  for (auto it = r.versions.rbegin(); it != r.versions.rend(); ++it)
    if (it->first == local) return it->second;
  return 0;  // older than any camera kept: no camera the front knows either
}

void ReplicaLink::apply(const ControlMessage& m) {
  if (m.op == ControlOp::stop) {
    stopped_ = true;
    return;
  }
  if (m.op == ControlOp::view) {
    if (m.scene_index >= scenes_.size() || scenes_.entries()[m.scene_index].name != m.scene_name) {
      log::error("rank {}: the front's scene {} ({}) is not this rank's: start every rank with the same scenes",
                 job_.rank(), m.scene_index, m.scene_name);
      return;
    }
    engine::ViewConfig config = m.config;
    config.settings = replica_settings(config.settings);
    if (config.mode == engine::Mode::sync) {
      if (m.ticket_slot >= TicketWindow::kSlots) {
        log::error("rank {}: ticket slot {} is outside the window", job_.rank(), m.ticket_slot);
        return;
      }
      config.sync_cluster.tickets = window_.tickets(m.ticket_slot);
      config.sync_cluster.replica = true;
      config.sync_cluster.job_done = [this, id = m.view](uint64_t frame, uint32_t job, std::vector<uint32_t> pixels,
                                                          const RayCounts& rays) {
        JobBatch b;
        b.view = id;
        b.work = {pixels.size(), rays.primary, rays.shadow, rays.secondary};
        b.frame = frame;
        b.job = job;
        b.pixels = std::move(pixels);
        std::lock_guard lock(outbox_mutex_);
        outbox_.push_back(std::move(b));
      };
    }
    Replica r;
    r.view = engine_.create_view(scenes_.entries()[m.scene_index].scene, config);
    if (m.pinned_time) r.view->pin_scene_time(*m.pinned_time);
    remember_camera(r, m.camera_version);
    if (config.mode == engine::Mode::frameless) {
      const std::vector<engine::ThreadChunks> parts =
          engine::partition_chunks(r.view->layout(), engine_.total_slots(), config.seed);
      for (int s = engine_.first_slot(); s < engine_.first_slot() + engine_.threads(); ++s)
        r.chunks.insert(r.chunks.end(), parts[size_t(s)].chunks.begin(), parts[size_t(s)].chunks.end());
      r.sent_version.assign(r.chunks.size(), 0);
    }
    replicas_[m.view] = std::move(r);
    return;
  }
  auto it = replicas_.find(m.view);
  if (it == replicas_.end()) return;  // a View this rank could not make
  Replica& r = it->second;
  switch (m.op) {
    case ControlOp::remove: {
      engine_.remove_view(r.view);  // no render thread of this rank uses it (or its ticket slot) now
      replicas_.erase(it);
      RemovedBatch removed;
      removed.view = m.view;
      sends_.room();
      sends_.post(encode_batch(removed));
      break;
    }
    case ControlOp::camera:
      r.view->set_camera(m.config.camera);
      remember_camera(r, m.camera_version);
      break;
    case ControlOp::settings: r.view->set_settings(replica_settings(m.config.settings)); break;
    case ControlOp::clock:
      if (m.pinned_time) r.view->pin_scene_time(*m.pinned_time);
      else r.view->unpin_scene_time();
      break;
    case ControlOp::frame:
      r.view->start_replica_frame({m.frame, m.config.camera, m.camera_version, m.config.settings, m.frame_time});
      break;
    case ControlOp::view:
    case ControlOp::stop: break;
  }
}

bool ReplicaLink::send_jobs() {
  bool sent = false;
  while (sends_.room()) {
    JobBatch b;
    {
      std::lock_guard lock(outbox_mutex_);
      if (outbox_.empty()) break;
      b = std::move(outbox_.front());
      outbox_.pop_front();
    }
    sends_.post(encode_batch(b));
    sent = true;
  }
  return sent;
}

bool ReplicaLink::send_chunks() {
  bool sent = false;
  for (auto& [id, r] : replicas_) {
    if (r.chunks.empty()) continue;
    if (!sends_.room()) break;  // the front is behind: these chunks age until it catches up
    const engine::View& v = *r.view;
    const engine::Framebuffer& fb = v.framebuffer();
    const engine::PointCache* points = v.points();
    const engine::ChunkLayout& layout = v.layout();
    ChunkBatch batch;
    batch.view = id;
    size_t bytes = 0;
    const size_t start = r.next;  // round robin: a full batch leaves the rest for the next one
    for (size_t k = 0; k < r.chunks.size() && bytes < kBatchBytes; ++k) {
      const size_t i = (start + k) % r.chunks.size();
      const uint32_t c = r.chunks[i];
      const uint64_t version = fb.chunk_version(c);
      if (version == r.sent_version[i]) continue;
      r.sent_version[i] = version;
      const engine::Chunk& chunk = layout.chunks[c];
      ChunkBatch::Chunk& out = batch.chunks.emplace_back();
      out.index = c;
      out.oldest_camera = fb.chunk_oldest_camera(c);
      out.newest_camera = fb.chunk_newest_camera(c);
      out.pixels.resize(chunk.size);
      for (uint32_t j = 0; j < chunk.size; ++j) {
        const uint32_t pixel = layout.order[chunk.begin + j];
        WirePixel& p = out.pixels[j];
        p.display = fb.load_acquire(fb.slot(pixel));  // the sample was stored before it
        glm::vec3 point;
        if (points && points->load(pixel, point, p.kind, p.sample)) {
          p.point[0] = point.x, p.point[1] = point.y, p.point[2] = point.z;
          p.camera = front_version(r, points->camera(pixel));
        }
      }
      bytes += chunk_wire_bytes(chunk.size);
      r.next = (i + 1) % r.chunks.size();
    }
    if (batch.chunks.empty()) continue;
    const engine::ViewStats now = v.stats();
    batch.work = {now.pixels - r.reported.pixels, now.rays.primary - r.reported.rays.primary,
                  now.rays.shadow - r.reported.rays.shadow, now.rays.secondary - r.reported.rays.secondary};
    r.reported = now;
    sends_.post(encode_batch(batch));
    sent = true;
  }
  return sent;
}

}  // namespace frameless::cluster
