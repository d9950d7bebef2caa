#include "net/session.h"

#include <fmt/format.h>

namespace frameless::net {
namespace {

nlohmann::json vec(glm::vec3 v) { return {v.x, v.y, v.z}; }

}  // namespace

Session::Session(std::string name, engine::Engine& engine, std::shared_ptr<const Scene> scene,
                 const SessionDefaults& d)
    : name_(std::move(name)), engine_(engine), scene_(std::move(scene)), mode_(d.mode) {
  engine::ViewConfig config;
  config.mode = d.mode;
  config.width = d.width;
  config.height = d.height;
  config.settings = d.settings;
  config.camera = {scene_->camera, 0};
  view_ = engine_.create_view(scene_, config);
  reset_tile_cache();
}

void Session::reset_tile_cache() {
  TileGrid grid(view_->width(), view_->height());
  tile_cache_.reset(grid.count(), grid.tile_size);
  shared_deltas_.clear();
  snapshot_time_ = {};  // the next snapshot() takes one of the new View
}

const ChunkSnapshot& Session::snapshot() {
  auto now = std::chrono::steady_clock::now();
  if (now - snapshot_time_ >= kSnapshotInterval) {
    snapshot_.take(*view_, ++snapshot_ids_);
    snapshot_time_ = now;
    shared_deltas_.clear();
  }
  return snapshot_;
}

Session::~Session() { engine_.remove_view(view_); }

uint32_t Session::set_camera(SessionClient* from, const CameraMessage& camera) {
  ++camera_sequence_;
  view_->set_camera({camera.spec, camera_sequence_});
  nlohmann::json forward = camera_json(camera.spec, camera_sequence_);
  forward["from_other"] = true;
  for (SessionClient* c : clients_)
    if (c != from) c->send_json(forward);
  return camera_sequence_;
}

void Session::apply_settings(const SettingsMessage& m) {
  engine::ViewSettings s = view_->settings();
  if (m.alpha) s.blend_alpha = *m.alpha;
  if (m.jitter) s.jitter = *m.jitter;
  if (m.shadows) s.shadows = *m.shadows;
  view_->set_settings(s);
  if (m.width && m.height && (*m.width != view_->width() || *m.height != view_->height())) {
    engine::ViewConfig config;
    config.mode = mode_;
    config.width = *m.width;
    config.height = *m.height;
    config.settings = s;
    config.camera = view_->camera();
    std::shared_ptr<engine::View> old = view_;
    view_ = engine_.create_view(scene_, config);
    engine_.remove_view(old);
    pixels_of_replaced_views_ += old->stats().pixels;
    reset_tile_cache();
    for (SessionClient* c : clients_) c->view_replaced();
  }
}

nlohmann::json Session::settings_json() const {
  engine::ViewSettings s = view_->settings();
  return {{"type", "settings"}, {"alpha", s.blend_alpha}, {"jitter", s.jitter}, {"shadows", s.shadows},
          {"width", view_->width()}, {"height", view_->height()}};
}

nlohmann::json Session::hello_json() const {
  const Scene& scene = *scene_;
  engine::CameraState camera = view_->camera();
  engine::ViewSettings s = view_->settings();
  TileGrid grid(view_->width(), view_->height());
  nlohmann::json encodings = nlohmann::json::array();
  for (Encoding e : kEncodings) encodings.push_back(to_string(e));
  nlohmann::json cam = camera_json(camera.spec, camera.sequence);
  cam.erase("type");
  return {{"type", "hello"},
          {"version", kProtocolVersion},
          {"session", name_},
          {"width", view_->width()},
          {"height", view_->height()},
          {"tile_size", grid.tile_size},
          {"tiles_x", grid.tiles_x},
          {"tiles_y", grid.tiles_y},
          {"encodings", encodings},
          {"max_unacked", kMaxUnackedDeltas},
          {"mode", engine::to_string(mode_)},
          {"scene", {{"name", scene.name}, {"bounds", {{"min", vec(scene.bounds().lower)}, {"max", vec(scene.bounds().upper)}}}}},
          {"camera", cam},
          {"settings", {{"alpha", s.blend_alpha}, {"jitter", s.jitter}, {"shadows", s.shadows}}},
          {"limits",
           {{"max_message_bytes", kMaxClientMessageBytes},
            {"max_width", kMaxWidth},
            {"max_height", kMaxHeight},
            {"min_width", kMinSize},
            {"min_height", kMinSize}}}};
}

uint64_t Session::rendered_pixels() const { return pixels_of_replaced_views_ + view_->stats().pixels; }

std::shared_ptr<Session> SessionRegistry::join(const std::string& requested, SessionClient* client) {
  // Private sessions get names no client can ask for (valid names have no '#').
  std::string name = requested.empty() ? fmt::format("#{}", ++private_counter_) : requested;
  auto it = sessions_.find(name);
  if (it == sessions_.end()) it = sessions_.emplace(name, std::make_shared<Session>(name, engine_, scene_, defaults_)).first;
  it->second->join(client);
  return it->second;
}

void SessionRegistry::leave(const std::shared_ptr<Session>& session, SessionClient* client) {
  session->leave(client);
  if (!session->clients().empty()) return;
  engine::ViewStats s = session->view()->stats();
  pixels_of_ended_sessions_ += session->rendered_pixels();
  rays_of_ended_sessions_ += s.rays.total();
  sessions_.erase(session->name());
}

uint64_t SessionRegistry::rendered_pixels() const {
  uint64_t total = pixels_of_ended_sessions_;
  for (const auto& [name, s] : sessions_) total += s->rendered_pixels();
  return total;
}

uint64_t SessionRegistry::rendered_rays() const {
  uint64_t total = rays_of_ended_sessions_;
  for (const auto& [name, s] : sessions_) total += s->view()->stats().rays.total();
  return total;
}

}  // namespace frameless::net
