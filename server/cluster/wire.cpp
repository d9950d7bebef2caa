#include "cluster/wire.h"

#include <cmath>
#include <cstring>
#include <limits>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace frameless::cluster {
namespace {

using nlohmann::json;

constexpr uint32_t kChunkMagic = 0x42434c46;  // "FLCB"
constexpr uint32_t kJobMagic = 0x424a4c46;    // "FLJB"
constexpr uint32_t kRemovedMagic = 0x4d524c46;  // "FLRM"
constexpr const char* kOps[] = {"view", "remove", "camera", "settings", "clock", "frame", "stop"};

json vec(glm::vec3 v) { return json::array({v.x, v.y, v.z}); }

// Numbers read as what they are written as: an integer member must be an integer JSON number in
// T's range, a float member a number within float's (a conversion out of range is undefined).
template <typename T>
T integer(const json& j) {
  if (j.is_number_unsigned()) {
    const uint64_t v = j.get<uint64_t>();
    if (v <= uint64_t(std::numeric_limits<T>::max())) return T(v);
  } else if (j.is_number_integer()) {
    const int64_t v = j.get<int64_t>();
    if (std::numeric_limits<T>::is_signed && v >= int64_t(std::numeric_limits<T>::min()) &&
        v <= int64_t(std::numeric_limits<T>::max()))
      return T(v);
  }
  throw WireError("control: an integer out of range, or not an integer");
}

float real(const json& j) {
  if (!j.is_number()) throw WireError("control: not a number");
  const double v = j.get<double>();
  if (!(std::abs(v) <= double(std::numeric_limits<float>::max()))) throw WireError("control: a number out of range");
  return float(v);
}

glm::vec3 to_vec(const json& j, const char* what) {
  if (!j.is_array() || j.size() != 3) throw WireError(fmt::format("{}: not 3 numbers", what));
  glm::vec3 v;
  for (int i = 0; i < 3; ++i) {
    if (!j[size_t(i)].is_number()) throw WireError(fmt::format("{}: not 3 numbers", what));
    v[i] = real(j[size_t(i)]);
  }
  return v;
}

json camera_json(const engine::CameraState& c) {
  return {{"eye", vec(c.spec.eye)}, {"look_at", vec(c.spec.look_at)}, {"up", vec(c.spec.up)},
          {"fov", c.spec.fov_degrees}, {"sequence", c.sequence}};
}

engine::CameraState to_camera(const json& j) {
  engine::CameraState c;
  c.spec.eye = to_vec(j.at("eye"), "eye");
  c.spec.look_at = to_vec(j.at("look_at"), "look_at");
  c.spec.up = to_vec(j.at("up"), "up");
  c.spec.fov_degrees = real(j.at("fov"));
  c.sequence = integer<uint32_t>(j.at("sequence"));
  if (find_camera_problem(c.spec)) throw WireError("camera: not a valid camera");
  return c;
}

json settings_json(const engine::ViewSettings& s) {
  json iso = json::array();
  for (float v : s.isovalues) iso.push_back(std::isnan(v) ? json(nullptr) : json(v));
  return {{"alpha", s.blend_alpha}, {"jitter", s.jitter}, {"shadows", s.shadows},
          {"shading", to_string(s.shading)}, {"pickup", s.camera_pickup_fraction}, {"reproject", s.reproject},
          {"isovalues", iso}};
}

engine::ViewSettings to_settings(const json& j) {
  engine::ViewSettings s;
  s.blend_alpha = real(j.at("alpha"));
  s.jitter = j.at("jitter").get<bool>();
  s.shadows = j.at("shadows").get<bool>();
  const std::string shading = j.at("shading").get<std::string>();
  if (shading != "full" && shading != "eyelight") throw WireError("settings: unknown shading");
  s.shading = shading == "full" ? Shading::full : Shading::eyelight;
  s.camera_pickup_fraction = real(j.at("pickup"));
  s.reproject = j.at("reproject").get<bool>();
  const json& iso = j.at("isovalues");
  if (!iso.is_array() || iso.size() != s.isovalues.size()) throw WireError("settings: isovalues");
  for (size_t i = 0; i < s.isovalues.size(); ++i) s.isovalues[i] = iso[i].is_null() ? NAN : real(iso[i]);
  if (!(s.blend_alpha > 0.0f && s.blend_alpha <= 1.0f) ||
      !(s.camera_pickup_fraction > 0.0f && s.camera_pickup_fraction <= 1.0f))
    throw WireError("settings: out of range");
  return s;
}

// Little-endian writes and bounds-checked reads (every rank of a job runs the same binary).
struct Writer {
  std::vector<uint8_t> out;
  template <class T>
  void put(T v) {
    const size_t at = out.size();
    out.resize(at + sizeof(T));
    std::memcpy(out.data() + at, &v, sizeof(T));
  }
  void put_bytes(const void* p, size_t n) {
    const size_t at = out.size();
    out.resize(at + n);
    if (n) std::memcpy(out.data() + at, p, n);
  }
};

struct Reader {
  std::span<const uint8_t> in;
  size_t at = 0;
  template <class T>
  T get() {
    T v;
    take(&v, sizeof(T));
    return v;
  }
  void take(void* p, size_t n) {
    if (n > in.size() - at) throw WireError("batch: truncated");
    if (n) std::memcpy(p, in.data() + at, n);
    at += n;
  }
  size_t left() const { return in.size() - at; }
};

// What chunk and job batches begin with: their kind, the View, the work done since the last.
void put_header(Writer& w, uint32_t magic, uint64_t view, const WireWork& work) {
  w.put(magic);
  w.put(view);
  w.put(work.pixels);
  w.put(work.primary);
  w.put(work.shadow);
  w.put(work.secondary);
}

void get_header(Reader& r, uint32_t magic, const char* not_it, uint64_t& view, WireWork& work) {
  if (r.get<uint32_t>() != magic) throw WireError(not_it);
  view = r.get<uint64_t>();
  work.pixels = r.get<uint64_t>();
  work.primary = r.get<uint64_t>();
  work.shadow = r.get<uint64_t>();
  work.secondary = r.get<uint64_t>();
}

}  // namespace

std::string encode_control(const ControlMessage& m) {
  json j = {{"op", kOps[int(m.op)]}, {"view", m.view}};
  switch (m.op) {
    case ControlOp::view: {
      const engine::ViewConfig& c = m.config;
      j["scene"] = m.scene_index;
      j["scene_name"] = m.scene_name;
      j["mode"] = engine::to_string(c.mode);
      j["width"] = c.width;
      j["height"] = c.height;
      j["chunk_size"] = c.chunk_size;
      j["seed"] = c.seed;
      j["rest"] = c.rest_when_converged;
      j["reshuffle"] = c.reshuffle_each_pass;
      j["coarse"] = c.coarse_while_moving;
      j["clock"] = c.clock_start;
      j["settings"] = settings_json(c.settings);
      j["camera"] = camera_json(c.camera);
      j["camera_version"] = m.camera_version;
      j["pinned"] = m.pinned_time ? json(*m.pinned_time) : json(nullptr);
      j["tickets"] = m.ticket_slot;
      break;
    }
    case ControlOp::camera:
      j["camera"] = camera_json(m.config.camera);
      j["camera_version"] = m.camera_version;
      break;
    case ControlOp::settings: j["settings"] = settings_json(m.config.settings); break;
    case ControlOp::clock: j["pinned"] = m.pinned_time ? json(*m.pinned_time) : json(nullptr); break;
    case ControlOp::frame:
      j["frame"] = m.frame;
      j["time"] = m.frame_time;
      j["camera"] = camera_json(m.config.camera);
      j["camera_version"] = m.camera_version;
      j["settings"] = settings_json(m.config.settings);
      break;
    case ControlOp::remove:
    case ControlOp::stop: break;
  }
  return j.dump();
}

ControlMessage decode_control(std::string_view text) {
  try {
    const json j = json::parse(text);
    ControlMessage m;
    const std::string op = j.at("op").get<std::string>();
    size_t i = 0;
    while (i < std::size(kOps) && op != kOps[i]) ++i;
    if (i == std::size(kOps)) throw WireError("control: unknown op " + op);
    m.op = ControlOp(i);
    m.view = integer<uint64_t>(j.at("view"));
    auto pinned = [&] {
      const json& p = j.at("pinned");
      if (!p.is_null()) m.pinned_time = real(p);
    };
    switch (m.op) {
      case ControlOp::view: {
        engine::ViewConfig& c = m.config;
        m.scene_index = integer<uint32_t>(j.at("scene"));
        m.scene_name = j.at("scene_name").get<std::string>();
        const std::string mode = j.at("mode").get<std::string>();
        if (mode != "frameless" && mode != "sync") throw WireError("control: unknown mode " + mode);
        c.mode = mode == "sync" ? engine::Mode::sync : engine::Mode::frameless;
        c.width = integer<int>(j.at("width"));
        c.height = integer<int>(j.at("height"));
        c.chunk_size = integer<int>(j.at("chunk_size"));
        if (c.width < 1 || c.height < 1 || c.width > 16384 || c.height > 16384 || c.chunk_size < 1 ||
            c.chunk_size > 65536)
          throw WireError("control: size out of range");
        c.seed = integer<uint64_t>(j.at("seed"));
        c.rest_when_converged = j.at("rest").get<bool>();
        c.reshuffle_each_pass = j.at("reshuffle").get<bool>();
        c.coarse_while_moving = j.at("coarse").get<bool>();
        c.clock_start = real(j.at("clock"));
        c.settings = to_settings(j.at("settings"));
        c.camera = to_camera(j.at("camera"));
        m.camera_version = integer<uint64_t>(j.at("camera_version"));
        pinned();
        m.ticket_slot = integer<uint32_t>(j.at("tickets"));
        break;
      }
      case ControlOp::camera:
        m.config.camera = to_camera(j.at("camera"));
        m.camera_version = integer<uint64_t>(j.at("camera_version"));
        break;
      case ControlOp::settings: m.config.settings = to_settings(j.at("settings")); break;
      case ControlOp::clock: pinned(); break;
      case ControlOp::frame:
        m.frame = integer<uint64_t>(j.at("frame"));
        m.frame_time = real(j.at("time"));
        m.config.camera = to_camera(j.at("camera"));
        m.camera_version = integer<uint64_t>(j.at("camera_version"));
        m.config.settings = to_settings(j.at("settings"));
        break;
      case ControlOp::remove:
      case ControlOp::stop: break;
    }
    return m;
  } catch (const json::exception& e) {
    throw WireError(std::string("control: ") + e.what());
  }
}

size_t chunk_wire_bytes(size_t pixels) { return 4 * sizeof(uint32_t) + pixels * sizeof(WirePixel); }

std::vector<uint8_t> encode_batch(const ChunkBatch& b) {
  Writer w;
  size_t bytes = 4 + 8 + 32 + 4;
  for (const ChunkBatch::Chunk& c : b.chunks) bytes += chunk_wire_bytes(c.pixels.size());
  w.out.reserve(bytes);
  put_header(w, kChunkMagic, b.view, b.work);
  w.put(uint32_t(b.chunks.size()));
  for (const ChunkBatch::Chunk& c : b.chunks) {
    w.put(c.index);
    w.put(c.oldest_camera);
    w.put(c.newest_camera);
    w.put(uint32_t(c.pixels.size()));
    w.put_bytes(c.pixels.data(), c.pixels.size() * sizeof(WirePixel));
  }
  return std::move(w.out);
}

std::vector<uint8_t> encode_batch(const JobBatch& b) {
  Writer w;
  put_header(w, kJobMagic, b.view, b.work);
  w.put(b.frame);
  w.put(b.job);
  w.put(uint32_t(b.pixels.size()));
  w.put_bytes(b.pixels.data(), b.pixels.size() * sizeof(uint32_t));
  return std::move(w.out);
}

std::vector<uint8_t> encode_batch(const RemovedBatch& b) {
  Writer w;
  w.put(kRemovedMagic);
  w.put(b.view);
  return std::move(w.out);
}

RemovedBatch decode_removed_batch(std::span<const uint8_t> bytes) {
  Reader r{bytes};
  if (r.get<uint32_t>() != kRemovedMagic) throw WireError("batch: not a removal");
  RemovedBatch b;
  b.view = r.get<uint64_t>();
  if (r.left()) throw WireError("batch: bytes after the removal");
  return b;
}

BatchKind batch_kind(std::span<const uint8_t> bytes) {
  Reader r{bytes};
  const uint32_t magic = r.get<uint32_t>();
  if (magic == kChunkMagic) return BatchKind::chunks;
  if (magic == kJobMagic) return BatchKind::job;
  if (magic == kRemovedMagic) return BatchKind::removed;
  throw WireError("batch: unknown kind");
}

ChunkBatch decode_chunk_batch(std::span<const uint8_t> bytes) {
  Reader r{bytes};
  ChunkBatch b;
  get_header(r, kChunkMagic, "batch: not a chunk batch", b.view, b.work);
  const uint32_t count = r.get<uint32_t>();
  if (count > r.left() / chunk_wire_bytes(0)) throw WireError("batch: more chunks than bytes");
  b.chunks.resize(count);
  for (ChunkBatch::Chunk& c : b.chunks) {
    c.index = r.get<uint32_t>();
    c.oldest_camera = r.get<uint32_t>();
    c.newest_camera = r.get<uint32_t>();
    const uint32_t n = r.get<uint32_t>();
    if (n > r.left() / sizeof(WirePixel)) throw WireError("batch: more pixels than bytes");
    c.pixels.resize(n);
    r.take(c.pixels.data(), size_t(n) * sizeof(WirePixel));
  }
  if (r.left()) throw WireError("batch: bytes after the last chunk");
  return b;
}

JobBatch decode_job_batch(std::span<const uint8_t> bytes) {
  Reader r{bytes};
  JobBatch b;
  get_header(r, kJobMagic, "batch: not a job batch", b.view, b.work);
  b.frame = r.get<uint64_t>();
  b.job = r.get<uint32_t>();
  const uint32_t n = r.get<uint32_t>();
  if (n != r.left() / sizeof(uint32_t) || r.left() % sizeof(uint32_t)) throw WireError("batch: pixel count");
  b.pixels.resize(n);
  r.take(b.pixels.data(), size_t(n) * sizeof(uint32_t));
  return b;
}

}  // namespace frameless::cluster
