#include "net/session.h"

#include <fmt/format.h>

namespace frameless::net {
namespace {

// The float as the shortest decimal that reads back as it (0.1f is 0.1, not 0.10000000149011612):
// what a client shows is what was asked for.
double as_json_number(float value) { return std::stod(fmt::format("{}", value)); }

}  // namespace

namespace {

nlohmann::json vec(glm::vec3 v) { return {v.x, v.y, v.z}; }

double mib(size_t bytes) { return double(bytes) / double(1 << 20); }

}  // namespace

size_t Session::memory_bytes(engine::Mode mode, int width, int height) {
  engine::ViewConfig config;
  config.mode = mode;
  config.width = width;
  config.height = height;
  TileGrid grid(width, height);
  size_t tile_cache = size_t(grid.count()) * size_t(grid.tile_size) * size_t(grid.tile_size) * 3;
  return engine::View::memory_bytes(config) + tile_cache;
}

Session::Session(std::string name, SessionContext& context)
    : name_(std::move(name)),
      context_(context),
      mode_(context.defaults.mode),
      camera_{context.scene->camera, 0},
      settings_(context.defaults.settings) {}

Session::~Session() {
  context_.builder.retire(std::move(view_));
  context_.budget.release(reserved_bytes_);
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

void Session::leave(SessionClient* client) { clients_.erase(client); }

std::optional<std::string> Session::request_view(int width, int height) {
  const std::pair<int, int> size{width, height};
  if (!building_ && view_ && std::pair{view_->width(), view_->height()} == size) return std::nullopt;
  if (building_ == size) {
    if (wanted_) {
      const size_t dropped = memory_bytes(mode_, wanted_->first, wanted_->second);
      context_.budget.release(dropped);
      reserved_bytes_ -= dropped;
    }
    wanted_.reset();
    return std::nullopt;
  }
  if (wanted_ == size) return std::nullopt;
  const size_t bytes = memory_bytes(mode_, width, height);
  const size_t replaced = wanted_ ? memory_bytes(mode_, wanted_->first, wanted_->second) : 0;
  context_.budget.release(replaced);
  if (!context_.budget.reserve(bytes)) {
    context_.budget.reserve(replaced);  // the replaced request stays as it was
    return fmt::format("{}x{} needs {:.0f} MiB and the server's Views have {:.0f} of {:.0f} MiB in use (--max-view-memory)",
                       width, height, mib(bytes), mib(context_.budget.used()), mib(context_.budget.limit()));
  }
  reserved_bytes_ += bytes;
  reserved_bytes_ -= replaced;
  if (building_) {
    wanted_ = size;  // built when the one in progress is done
    return std::nullopt;
  }
  building_ = size;
  engine::ViewConfig config;
  config.mode = mode_;
  config.width = width;
  config.height = height;
  config.settings = settings_;
  config.camera = camera_;
  ViewBuilder* builder = &context_.builder;
  builder->build(context_.scene, config, [weak = weak_from_this(), builder, size](std::shared_ptr<engine::View> v) {
    if (auto self = weak.lock()) return self->view_built(std::move(v), size);
    builder->retire(std::move(v));  // the session ended meanwhile; it gave its memory back then
  });
  return std::nullopt;
}

void Session::view_built(std::shared_ptr<engine::View> view, std::pair<int, int> size) {
  building_.reset();
  if (wanted_) {
    // A newer size was asked for while this one was built: skip this one.
    const size_t bytes = memory_bytes(mode_, size.first, size.second);
    context_.budget.release(bytes);
    reserved_bytes_ -= bytes;
    context_.builder.retire(std::move(view));
    std::pair<int, int> next = *wanted_;
    wanted_.reset();
    const size_t next_bytes = memory_bytes(mode_, next.first, next.second);
    context_.budget.release(next_bytes);  // request_view reserves it again, so it cannot fail
    reserved_bytes_ -= next_bytes;
    request_view(next.first, next.second);
    return;
  }
  const bool replacing = view_ != nullptr;
  if (replacing) {
    pixels_of_replaced_views_ += view_->stats().pixels;
    rays_of_replaced_views_ += view_->stats().rays.total();
    context_.budget.release(view_bytes_);
    reserved_bytes_ -= view_bytes_;
    context_.builder.retire(std::move(view_));
  }
  view_ = std::move(view);
  view_bytes_ = memory_bytes(mode_, size.first, size.second);
  // Cameras and settings that came while it was built.
  view_->set_camera(camera_);
  view_->set_settings(settings_);
  reset_tile_cache();
  for (SessionClient* c : std::set<SessionClient*>(clients_)) c->view_ready();
  // The settings at the new size, after the ones that answered the request at the old size.
  if (replacing) {
    const nlohmann::json settings = settings_json();
    for (SessionClient* c : clients_) c->settings_changed(settings);
  }
}

uint32_t Session::set_camera(SessionClient* from, const CameraMessage& camera) {
  camera_ = {camera.spec, ++camera_sequence_};
  if (view_) view_->set_camera(camera_);
  nlohmann::json forward = camera_json(camera.spec, camera_sequence_);
  forward["from_other"] = true;
  for (SessionClient* c : clients_)
    if (c != from) c->peer_camera(forward);
  return camera_sequence_;
}

std::optional<std::string> Session::apply_settings(const SettingsMessage& m) {
  if (m.alpha) settings_.blend_alpha = *m.alpha;
  if (m.jitter) settings_.jitter = *m.jitter;
  if (m.reproject) settings_.reproject = *m.reproject;
  if (m.shadows) settings_.shadows = *m.shadows;
  // Only a change of what is rendered touches the View: it starts its convergence over.
  if (view_ && (m.alpha || m.jitter || m.shadows || m.reproject)) view_->set_settings(settings_);
  std::optional<std::string> refused;
  if (m.width && m.height) refused = request_view(*m.width, *m.height);
  nlohmann::json settings = settings_json();
  for (SessionClient* c : clients_) c->settings_changed(settings);
  return refused;
}

nlohmann::json Session::settings_json() const {
  std::pair<int, int> size = view_ ? std::pair{view_->width(), view_->height()} : building_.value_or(std::pair{0, 0});
  return {{"type", "settings"}, {"alpha", as_json_number(settings_.blend_alpha)}, {"jitter", settings_.jitter},
          {"shadows", settings_.shadows}, {"reproject", settings_.reproject}, {"width", size.first}, {"height", size.second}};
}

nlohmann::json Session::hello_json() const {
  const Scene& scene = *context_.scene;
  TileGrid grid(view_->width(), view_->height());
  nlohmann::json encodings = encoding_names();
  nlohmann::json cam = camera_json(camera_.spec, camera_.sequence);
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
          {"scene_time", view_->scene_time()},
          {"settings",
           {{"alpha", as_json_number(settings_.blend_alpha)},
            {"jitter", settings_.jitter},
            {"shadows", settings_.shadows},
            {"reproject", settings_.reproject}}},
          {"limits",
           {{"max_message_bytes", kMaxClientMessageBytes},
            {"max_width", kMaxWidth},
            {"max_height", kMaxHeight},
            {"min_width", kMinSize},
            {"min_height", kMinSize}}}};
}

uint64_t Session::rendered_pixels() const { return pixels_of_replaced_views_ + (view_ ? view_->stats().pixels : 0); }

uint64_t Session::rendered_rays() const {
  return rays_of_replaced_views_ + (view_ ? view_->stats().rays.total() : 0);
}

std::variant<std::shared_ptr<Session>, std::string> SessionRegistry::join(const std::string& requested,
                                                                          SessionClient* client) {
  // Private sessions get names no client can ask for (valid names have no '#').
  std::string name = requested.empty() ? fmt::format("#{}", ++private_counter_) : requested;
  auto it = sessions_.find(name);
  if (it == sessions_.end()) {
    if (sessions_.size() >= max_sessions_)
      return fmt::format("the server has {} sessions, its limit (--max-sessions)", sessions_.size());
    auto session = std::make_shared<Session>(name, context_);
    if (auto refused = session->request_view(context_.defaults.width, context_.defaults.height))
      return "a new session of " + *refused;
    it = sessions_.emplace(name, std::move(session)).first;
  }
  it->second->join(client);
  return it->second;
}

void SessionRegistry::leave(const std::shared_ptr<Session>& session, SessionClient* client) {
  session->leave(client);
  if (!session->clients().empty()) return;
  pixels_of_ended_sessions_ += session->rendered_pixels();
  rays_of_ended_sessions_ += session->rendered_rays();
  sessions_.erase(session->name());
}

uint64_t SessionRegistry::rendered_pixels() const {
  uint64_t total = pixels_of_ended_sessions_;
  for (const auto& [name, s] : sessions_) total += s->rendered_pixels();
  return total;
}

uint64_t SessionRegistry::rendered_rays() const {
  uint64_t total = rays_of_ended_sessions_;
  for (const auto& [name, s] : sessions_) total += s->rendered_rays();
  return total;
}

}  // namespace frameless::net
