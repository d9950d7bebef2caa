#include "net/delta_stream.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>

#include <glm/geometric.hpp>

namespace frameless::net {

void DeltaStream::reset(const engine::View& view) {
  grid_ = TileGrid(view.width(), view.height());
  chunk_tiles_ = tiles_of_chunks(view.layout(), grid_);
  sent_versions_.assign(view.layout().chunks.size(), 0);
  baseline_ = 0;
  tile_changed_.assign(size_t(grid_.count()), 0);
  tile_chunk_.assign(size_t(grid_.count()), -1);
  bool one_to_one = true;
  for (size_t c = 0; c < chunk_tiles_.size(); ++c) {
    one_to_one &= chunk_tiles_[c].size() == 1 && tile_chunk_[chunk_tiles_[c][0]] == -1;
    if (!chunk_tiles_[c].empty()) tile_chunk_[chunk_tiles_[c][0]] = int64_t(c);
  }
  if (!one_to_one || chunk_tiles_.size() != size_t(grid_.count())) tile_chunk_.assign(size_t(grid_.count()), -1);
  chunk_pixels_.assign(chunk_tiles_.size(), 0);
  for (size_t c = 0; c < chunk_tiles_.size(); ++c)
    for (uint32_t t : chunk_tiles_[c])
      chunk_pixels_[c] += uint64_t(grid_.tile_width(int(t))) * uint64_t(grid_.tile_height(int(t)));
  chunk_sent_at_.assign(chunk_tiles_.size(), last_sent_);
  sent_signature_.assign(size_t(grid_.count()), Signature{});
  lossy_.assign(chunk_tiles_.size(), 0);
  lossy_chunks_ = 0;
  partial_ = false;
  // Deltas of the old View still in flight do not count against the new one.
  last_acked_ = last_sent_;
}

void DeltaStream::camera_sent(uint32_t session_sequence, uint32_t client_sequence, double client_time) {
  cameras_.push_back({session_sequence, client_sequence, client_time});
  if (cameras_.size() > kCamerasKept) cameras_.pop_front();
}

void ChunkSnapshot::take(const engine::View& view, uint64_t new_id) {
  const size_t n = view.layout().chunks.size();
  versions.resize(n);
  cameras.resize(n);
  oldest_cameras.resize(n);
  const engine::Framebuffer& fb = view.framebuffer();
  for (uint32_t c = 0; c < n; ++c) {
    versions[c] = fb.chunk_version(c);  // acquire: the chunk's pixels are at least this new
    cameras[c] = fb.chunk_newest_camera(c);
    oldest_cameras[c] = fb.chunk_oldest_camera(c);
  }
  id = new_id;
}

std::optional<std::vector<uint8_t>> DeltaStream::next(const engine::View& view, const DeltaFormat& format,
                                                      double server_time_ms, DeltaStats* stats,
                                                      size_t budget_bytes) {
  own_snapshot_.take(view, own_snapshot_.id + 1);
  return next(view, own_snapshot_, format, server_time_ms, stats, nullptr, nullptr, budget_bytes);
}

namespace {

// The members of a delta's header that differ between the clients sharing its payload.
void set_client_fields(std::vector<uint8_t>& bytes, uint32_t sequence, std::pair<uint32_t, double> newest,
                       std::pair<uint32_t, double> oldest, double server_time_ms) {
  std::memcpy(&bytes[8], &sequence, 4);
  std::memcpy(&bytes[12], &newest.first, 4);
  std::memcpy(&bytes[16], &newest.second, 8);
  std::memcpy(&bytes[24], &server_time_ms, 8);
  std::memcpy(&bytes[32], &oldest.first, 4);
  std::memcpy(&bytes[40], &oldest.second, 8);
}

}  // namespace

std::optional<std::vector<uint8_t>> DeltaStream::next(const engine::View& view, const ChunkSnapshot& snapshot,
                                                      const DeltaFormat& format, double server_time_ms,
                                                      DeltaStats* stats, TileCache* cache, SharedDeltas* shared,
                                                      size_t budget_bytes, const DeltaFormat* over_budget) {
  if (!can_send() || sent_versions_.empty() || snapshot.versions.size() != sent_versions_.size())
    return std::nullopt;
  if (!partial_ && snapshot.id == baseline_) return std::nullopt;
  // What changed since this client got it, and what it has only lossy (to be sent exact).
  changed_.clear();
  for (uint32_t c = 0; c < sent_versions_.size(); ++c)
    if (snapshot.versions[c] != sent_versions_[c] || (lossy_[c] && !over_budget)) changed_.push_back(c);
  const size_t all_changed = changed_.size();
  const bool budgeted = view.mode() == engine::Mode::frameless && budget_bytes != std::numeric_limits<size_t>::max();
  // Over budget in the client's own encoding while the camera moves: JPEG (over_budget), so
  // more of the moving picture goes per delta; the exact tiles follow once it holds still.
  const bool lossy = budgeted && over_budget && estimated_bytes(format) > double(budget_bytes);
  const DeltaFormat& chosen = lossy ? *over_budget : format;
  if (budgeted) choose_within(view, budget_bytes, chosen);
  const bool whole = changed_.size() == all_changed;
  // A delta of the whole change from a snapshot is the same for every client sent that snapshot
  // before: built once. One of a budget's choice, or lossy, is this client's own.
  const bool shareable = shared && whole && !partial_ && !lossy;
  const SharedDeltas::Key key{baseline_, snapshot.id, chosen};
  const SharedDeltas::Entry* entry = shareable ? shared->find(key) : nullptr;
  if (entry) {
    ++shared->reused;
  } else {
    SharedDeltas::Entry built = build(view, snapshot, chosen, cache, changed_);
    entry = shareable ? &shared->put(key, std::move(built)) : &(scratch_ = std::move(built));
  }
  // Whether built now or by another client, this client has now been sent these chunks.
  for (uint32_t c : changed_) {
    sent_versions_[c] = snapshot.versions[c];
    lossy_chunks_ += size_t(lossy) - size_t(lossy_[c]);
    lossy_[c] = uint8_t(lossy);
  }
  partial_ = !whole || lossy_chunks_ > 0;
  if (!partial_) baseline_ = snapshot.id;
  if (entry->bytes.empty()) return std::nullopt;

  ++last_sent_;
  for (uint32_t c : changed_) {
    chunk_sent_at_[c] = last_sent_;
    for (uint32_t t : chunk_tiles_[c]) sent_signature_[t] = signature_of(view, t);
  }
  if (entry->stats.pixels > 0) {
    double& bpp = bytes_per_pixel(chosen);
    const double measured = double(entry->bytes.size()) / double(entry->stats.pixels);
    bpp = bpp > 0.0 ? 0.7 * bpp + 0.3 * measured : measured;
  }
  // Echo this client's own cameras that the pixels reflect, newest and oldest (others in the
  // session steer too).
  std::vector<uint8_t> bytes = entry->bytes;
  set_client_fields(bytes, last_sent_, own_camera_at(entry->newest_camera), own_camera_at(entry->oldest_camera),
                    server_time_ms);
  if (stats) {
    *stats = entry->stats;
    stats->chunks_sent = changed_.size();
    stats->chunks_left = all_changed - changed_.size();
    stats->encoding = chosen.encoding;
    stats->jpeg_quality = chosen.encoding == Encoding::jpeg ? std::clamp(chosen.jpeg_quality, 1, 100) : 0;
  }
  return bytes;
}

double& DeltaStream::bytes_per_pixel(const DeltaFormat& format) {
  if (format.encoding == Encoding::jpeg)
    return jpeg_bytes_per_pixel_[std::clamp(format.jpeg_quality, 1, 100)][format.geometry ? 1 : 0];
  return bytes_per_pixel_[size_t(format.encoding)][format.geometry ? 1 : 0];
}

DeltaStream::Signature DeltaStream::signature_of(const engine::View& view, uint32_t t) const {
  Signature s{};
  const int x0 = grid_.x0(int(t)), y0 = grid_.y0(int(t)), w = grid_.tile_width(int(t)), h = grid_.tile_height(int(t));
  uint32_t row[kTileSize * 4];
  if (w > int(std::size(row))) return s;
  size_t k = 0;
  for (int j = 0; j < 4; ++j) {
    view.framebuffer().read_row(x0, y0 + (2 * j + 1) * h / 8, w, row);
    for (int i = 0; i < 4; ++i) {
      const uint32_t p = row[(2 * i + 1) * w / 8];
      s[k++] = uint8_t(p), s[k++] = uint8_t(p >> 8), s[k++] = uint8_t(p >> 16);
    }
  }
  return s;
}

namespace {

// About how JPEG's size goes with quality, for a first guess only (the first delta at a quality
// measures it): libjpeg scales its quantisation tables by 50/q below 50 and by 2 - q/50 above;
// size goes about as that scale to the -0.6 (q35 0.65x the size of q65, q90 2.1x).
double jpeg_size_factor(int quality) {
  const double scale = quality < 50 ? 50.0 / quality : 2.0 - quality / 50.0;
  return std::pow(std::max(scale, 0.02), -0.6);
}

}  // namespace

double DeltaStream::estimated_bytes_per_pixel(const DeltaFormat& format) {
  // Before this client's first delta of a format, guess from what the encodings usually make.
  static constexpr double kFirstGuess[kEncodingCount] = {3.0, 1.5, 0.4};
  const double bpp = bytes_per_pixel(format);
  if (bpp > 0.0) return bpp;
  // A JPEG quality not sent yet: what the nearest one sent made, scaled, until one delta
  // measures it.
  if (format.encoding == Encoding::jpeg) {
    const int q = std::clamp(format.jpeg_quality, 1, 100), g = format.geometry ? 1 : 0;
    for (int d = 1; d < 100; ++d)
      for (int near : {q - d, q + d})
        if (near >= 1 && near <= 100 && jpeg_bytes_per_pixel_[near][g] > 0.0)
          return jpeg_bytes_per_pixel_[near][g] * jpeg_size_factor(q) / jpeg_size_factor(near);
  }
  return kFirstGuess[size_t(format.encoding)] + (format.geometry ? 0.1 : 0.0);
}

double DeltaStream::estimated_bytes(const DeltaFormat& format) {
  double pixels = 0.0;
  for (uint32_t c : changed_) pixels += double(chunk_pixels_[c]);
  return pixels * estimated_bytes_per_pixel(format);
}

void DeltaStream::choose_within(const engine::View& view, size_t budget_bytes, const DeltaFormat& format) {
  const double bpp = estimated_bytes_per_pixel(format);
  if (estimated_bytes(format) <= double(budget_bytes)) return;
  // What a chunk's claim is: how far its tiles are now from what this client has of them, plus
  // the deltas it waited (one waited delta weighs as much as 1 in every sample's channel).
  static constexpr double kWaitWeight = 48.0;
  std::vector<std::pair<double, uint32_t>> claims;
  claims.reserve(changed_.size());
  for (uint32_t c : changed_) {
    double distance = 0.0;
    for (uint32_t t : chunk_tiles_[c]) {
      const Signature now = signature_of(view, t);
      for (size_t k = 0; k < now.size(); ++k) distance += std::abs(int(now[k]) - int(sent_signature_[t][k]));
    }
    claims.emplace_back(distance + kWaitWeight * double(last_sent_ - chunk_sent_at_[c]), c);
  }
  std::sort(claims.begin(), claims.end(), [](const auto& a, const auto& b) {
    return a.first != b.first ? a.first > b.first : a.second < b.second;
  });
  changed_.clear();
  double bytes = 0.0;
  for (auto [claim, c] : claims) {
    const double more = double(chunk_pixels_[c]) * bpp;
    if (!changed_.empty() && bytes + more > double(budget_bytes)) break;
    changed_.push_back(c);
    bytes += more;
  }
  std::sort(changed_.begin(), changed_.end());
}

std::pair<uint32_t, double> DeltaStream::own_camera_at(uint32_t session_sequence) const {
  for (auto it = cameras_.rbegin(); it != cameras_.rend(); ++it)
    if (it->session_sequence <= session_sequence) return {it->client_sequence, it->client_time};
  return {0, 0.0};
}

SharedDeltas::Entry DeltaStream::build(const engine::View& view, const ChunkSnapshot& snapshot,
                                       const DeltaFormat& format, TileCache* cache,
                                       const std::vector<uint32_t>& chunks) {
  SharedDeltas::Entry entry;
  uint64_t coalesced = 0;
  bool any = false;
  entry.oldest_camera = UINT32_MAX;
  for (uint32_t c : chunks) {
    uint64_t v = snapshot.versions[c];
    any = true;
    coalesced += v > sent_versions_[c] ? v - sent_versions_[c] - 1 : 0;
    entry.newest_camera = std::max(entry.newest_camera, snapshot.cameras[c]);
    entry.oldest_camera = std::min(entry.oldest_camera, snapshot.oldest_cameras[c]);
    for (uint32_t t : chunk_tiles_[c]) tile_changed_[t] = 1;
  }
  if (!any) return entry;

  Delta d;
  d.encoding = format.encoding;
  d.width = uint32_t(grid_.width);
  d.height = uint32_t(grid_.height);
  d.tile_size = uint16_t(grid_.tile_size);
  for (uint32_t t = 0; t < tile_changed_.size(); ++t)
    if (tile_changed_[t]) d.tiles.push_back(t), tile_changed_[t] = 0;
  d.rgb.resize(raw_payload_bytes(grid_, d.tiles));
  std::vector<uint32_t> tile(size_t(grid_.tile_size) * size_t(grid_.tile_size));
  const engine::Framebuffer& fb = view.framebuffer();
  const bool tiled = fb.stored_in_tiles(grid_.tile_size);
  const bool cached = cache && tiled && view.mode() == engine::Mode::frameless && tile_chunk_[0] >= 0 &&
                      cache->sized_for(grid_.count());
  // A sync frame may be swapped while we copy: the Framebuffer copies again (the versions just
  // taken are then older than the pixels, so the next delta repeats them: nothing lost).
  fb.read_consistent([&] {
    uint8_t* out = d.rgb.data();
    for (uint32_t t : d.tiles) {
      int x0 = grid_.x0(int(t)), y0 = grid_.y0(int(t)), w = grid_.tile_width(int(t)), h = grid_.tile_height(int(t));
      const size_t bytes = size_t(w) * size_t(h) * 3;
      // The version this client is being sent: the cached copy serves it if read at that version
      // (pixels read after a version are at least that new, so sharing them loses nothing).
      const uint64_t version = cached ? snapshot.versions[size_t(tile_chunk_[t])] : 0;
      if (cached && cache->fresh(t, version)) {
        std::memcpy(out, cache->slot(t), bytes);
        out += bytes;
        continue;
      }
      if (tiled) {
        fb.read_tile(int(t) % grid_.tiles_x, int(t) / grid_.tiles_x, w, h, tile.data());
      } else {
        for (int y = 0; y < h; ++y) fb.read_row(x0, y0 + y, w, tile.data() + size_t(y * w));
      }
      uint8_t* first = out;
      for (int i = 0; i < w * h; ++i) {
        uint32_t p = tile[size_t(i)];
        *out++ = uint8_t(p);
        *out++ = uint8_t(p >> 8);
        *out++ = uint8_t(p >> 16);
      }
      if (cached) {
        std::memcpy(cache->slot(t), first, bytes);
        cache->mark(t, version);
      }
    }
  });
  if (format.geometry && view.points()) d.geometry = read_geometry(view, d.tiles, d.rgb);
  entry.stats = {d.tiles.size(), d.rgb.size() / 3, coalesced};
  entry.bytes = encode_delta(d, format.jpeg_quality);
  return entry;
}

DeltaGeometry DeltaStream::read_geometry(const engine::View& view, const std::vector<uint32_t>& tiles,
                                         std::vector<uint8_t>& rgb) const {
  const engine::PointCache& points = *view.points();
  DeltaGeometry g;
  // The cameras met so far: version -> index (a delta meets a handful).
  std::vector<std::pair<uint32_t, uint8_t>> known;
  std::vector<Camera> cameras;
  auto camera_index = [&](uint32_t version) -> uint8_t {
    for (auto [v, i] : known)
      if (v == version) return i;
    uint8_t index = DeltaGeometry::kNoCamera;
    if (g.cameras.size() < DeltaGeometry::kMaxCameras) {
      if (std::optional<CameraSpec> spec = view.camera_at(version)) {
        const Camera& c = cameras.emplace_back(*spec, view.width(), view.height());
        std::array<float, 12> record{};
        const glm::vec3 v[4] = {c.spec().eye, c.top_left(), c.right(), c.down()};
        for (int k = 0; k < 4; ++k)
          for (int a = 0; a < 3; ++a) record[size_t(3 * k + a)] = v[k][a];
        index = uint8_t(g.cameras.size());
        g.cameras.push_back(record);
      }
    }
    known.emplace_back(version, index);
    return index;
  };
  for (uint32_t t : tiles) {
    const int x0 = grid_.x0(int(t)), y0 = grid_.y0(int(t)), w = grid_.tile_width(int(t)), h = grid_.tile_height(int(t));
    for (int y = y0; y < y0 + h; ++y)
      for (int x = x0; x < x0 + w; ++x) {
        const uint32_t p = uint32_t(y) * uint32_t(grid_.width) + uint32_t(x);
        glm::vec3 point;
        uint32_t kind, rgba;
        uint8_t index = DeltaGeometry::kNoCamera;
        float depth = 0.0f;
        if (points.load(p, point, kind, rgba)) {
          // The sample's own colour, not the display's: read together, colour and point are of
          // one sample (the display may meanwhile hold a newer one, or a reprojected colour).
          const size_t o = (g.depth.size()) * 3;
          rgb[o] = uint8_t(rgba), rgb[o + 1] = uint8_t(rgba >> 8), rgb[o + 2] = uint8_t(rgba >> 16);
          index = camera_index(points.camera(p));
          if (index != DeltaGeometry::kNoCamera) {
            const Camera& c = cameras[index];
            // The forward distance is the ray parameter of the pixel centre's direction: a
            // client rebuilds the point as eye + depth (top_left + (x+.5) right + (y+.5) down).
            depth = kind == engine::PointCache::kBackground ? HUGE_VALF : glm::dot(point - c.spec().eye, c.forward());
            if (!(depth > 0.0f)) index = DeltaGeometry::kNoCamera, depth = 0.0f;
          }
        }
        g.depth.push_back(depth);
        g.camera_of.push_back(index);
      }
  }
  return g;
}

bool DeltaStream::ack(uint32_t seq) {
  if (seq > last_sent_) return false;
  last_acked_ = std::max(last_acked_, seq);
  return true;
}

}  // namespace frameless::net
