#include "net/session.h"

#include <fmt/format.h>

#include <cmath>

#include "scene/isosurface.h"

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
      scene_(&context.scenes.first()),
      camera_{scene_->scene->camera, 0},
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

std::optional<std::string> Session::request_view(const ViewRequest& request) {
  if (!building_ && view_ && ViewRequest{view_->width(), view_->height(), scene_of_view_} == request) return std::nullopt;
  if (building_ == request) {
    if (wanted_) {
      const size_t dropped = request_bytes(*wanted_);
      context_.budget.release(dropped);
      reserved_bytes_ -= dropped;
    }
    wanted_.reset();
    return std::nullopt;
  }
  if (wanted_ == request) return std::nullopt;
  const size_t bytes = request_bytes(request);
  const size_t replaced = wanted_ ? request_bytes(*wanted_) : 0;
  context_.budget.release(replaced);
  if (!context_.budget.reserve(bytes)) {
    context_.budget.reserve(replaced);  // the replaced request stays as it was
    return fmt::format("{}x{} needs {:.0f} MiB and the server's Views have {:.0f} of {:.0f} MiB in use (--max-view-memory)",
                       request.width, request.height, mib(bytes), mib(context_.budget.used()),
                       mib(context_.budget.limit()));
  }
  reserved_bytes_ += bytes;
  reserved_bytes_ -= replaced;
  if (building_) {
    wanted_ = request;  // built when the one in progress is done
    return std::nullopt;
  }
  building_ = request;
  engine::ViewConfig config;
  config.mode = mode_;
  config.width = request.width;
  config.height = request.height;
  config.settings = settings_;
  config.camera = camera_;
  config.chunk_size = context_.defaults.chunk_size;
  config.reshuffle_each_pass = context_.defaults.reshuffle_each_pass;
  config.coarse_while_moving = context_.defaults.coarse_while_moving;
  ViewBuilder* builder = &context_.builder;
  builder->build(request.scene->scene, config,
                 [weak = weak_from_this(), builder, request](std::shared_ptr<engine::View> v) {
                   if (auto self = weak.lock()) return self->view_built(std::move(v), request);
                   builder->retire(std::move(v));  // the session ended meanwhile; it gave its memory back then
                 });
  return std::nullopt;
}

void Session::view_built(std::shared_ptr<engine::View> view, const ViewRequest& request) {
  building_.reset();
  if (wanted_) {
    // A newer View was asked for while this one was built: skip this one.
    const size_t bytes = request_bytes(request);
    context_.budget.release(bytes);
    reserved_bytes_ -= bytes;
    context_.builder.retire(std::move(view));
    ViewRequest next = *wanted_;
    wanted_.reset();
    const size_t next_bytes = request_bytes(next);
    context_.budget.release(next_bytes);  // request_view reserves it again, so it cannot fail
    reserved_bytes_ -= next_bytes;
    request_view(next);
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
  scene_of_view_ = request.scene;
  if (scene_of_view_ == scene_) switching_scene_ = false;
  view_bytes_ = request_bytes(request);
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

std::optional<std::string> Session::switch_scene(const std::string& name) {
  const SceneCatalog::Entry* entry = context_.scenes.find(name);
  if (!entry) return context_.scenes.unknown_name_problem(name);
  const std::pair<int, int> size = current_size();
  if (auto refused = request_view({size.first, size.second, entry})) return refused;
  scene_ = entry;
  settings_.isovalues = SceneState().isovalues;  // the new scene's own
  // The new scene from its own camera; a newer sequence, so clients take it over the old one.
  camera_ = {entry->scene->camera, ++camera_sequence_};
  switching_scene_ = view_ != nullptr && scene_of_view_ != scene_;
  return std::nullopt;
}

std::pair<int, int> Session::current_size() const {
  if (wanted_) return {wanted_->width, wanted_->height};
  if (building_) return {building_->width, building_->height};
  return {view_->width(), view_->height()};
}

uint32_t Session::set_camera(SessionClient* from, const CameraMessage& camera) {
  // Until the new scene's hello, clients steer the old scene: their cameras are not the new one's.
  if (switching_scene_) return camera_sequence_;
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
  if (m.isovalues)
    for (size_t i = 0; i < m.isovalues->size() && i < kMaxVolumes; ++i) settings_.isovalues[i] = (*m.isovalues)[i];
  // Only a change of what is rendered touches the View: it starts its convergence over.
  if (view_ && (m.alpha || m.jitter || m.shadows || m.reproject || m.isovalues)) view_->set_settings(settings_);
  std::optional<std::string> refused;
  if (m.width && m.height) refused = request_view({*m.width, *m.height, scene_});
  nlohmann::json settings = settings_json();
  for (SessionClient* c : clients_) c->settings_changed(settings);
  return refused;
}

std::optional<Session::Refusal> Session::isovalues_problem(const std::vector<float>& isovalues) const {
  if (switching_scene_ || !view_) return Refusal{"bad_state", "/isovalues", "the session's scene is still being built"};
  const auto& volumes = scene_->scene->volumes();
  if (isovalues.size() != volumes.size())
    return Refusal{"bad_field", "/isovalues", fmt::format("{} isovalues, but the scene \"{}\" has {} volumes", isovalues.size(),
                                            scene_->name, volumes.size())};
  for (size_t i = 0; i < isovalues.size(); ++i) {
    const glm::vec2 range = volumes[i]->range();
    if (!(isovalues[i] >= range.x && isovalues[i] <= range.y))
      return Refusal{"bad_field", fmt::format("/isovalues/{}", i),
                     fmt::format("{} is outside volume {}'s values [{}, {}]", isovalues[i], i, range.x, range.y)};
  }
  return std::nullopt;
}

nlohmann::json Session::isovalues_json() const {
  nlohmann::json values = nlohmann::json::array();
  if (!scene_of_view_) return values;
  const auto& volumes = scene_of_view_->scene->volumes();
  for (size_t i = 0; i < volumes.size(); ++i)
    values.push_back(as_json_number(std::isnan(settings_.isovalues[i]) ? volumes[i]->isovalue() : settings_.isovalues[i]));
  return values;
}

nlohmann::json Session::settings_json() const {
  std::pair<int, int> size = view_ || building_ ? current_size() : std::pair{0, 0};
  return {{"type", "settings"}, {"alpha", as_json_number(settings_.blend_alpha)}, {"jitter", settings_.jitter},
          {"shadows", settings_.shadows}, {"reproject", settings_.reproject}, {"isovalues", isovalues_json()},
          {"width", size.first}, {"height", size.second}};
}

nlohmann::json Session::hello_json() const {
  const Scene& scene = *scene_of_view_->scene;
  TileGrid grid(view_->width(), view_->height());
  nlohmann::json encodings = encoding_names();
  nlohmann::json cam = camera_json(camera_.spec, camera_.sequence);
  cam.erase("type");
  // The scene's own camera: where Home returns to.
  nlohmann::json home = camera_json(scene.camera, 0);
  home.erase("type");
  home.erase("seq");
  nlohmann::json volumes = nlohmann::json::array();
  for (const auto& v : scene.volumes())
    volumes.push_back({{"min", as_json_number(v->range().x)}, {"max", as_json_number(v->range().y)},
                       {"isovalue", as_json_number(v->isovalue())}});
  nlohmann::json viewpoints = nlohmann::json::array();
  for (const Scene::Viewpoint& v : scene.viewpoints) {
    nlohmann::json c = camera_json(v.camera, 0);
    c.erase("type");
    c.erase("seq");
    c["name"] = v.name;
    viewpoints.push_back(std::move(c));
  }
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
          {"scene",
           {{"name", scene_of_view_->name},
            {"title", scene.name},
            {"bounds", {{"min", vec(scene.bounds().lower)}, {"max", vec(scene.bounds().upper)}}},
            {"camera", home},
            {"volumes", volumes},
            {"cameras", viewpoints},
            {"notes", scene.notes}}},
          {"scenes", context_.scenes.names()},
          {"camera", cam},
          {"scene_time", view_->scene_time()},
          {"settings",
           {{"alpha", as_json_number(settings_.blend_alpha)},
            {"jitter", settings_.jitter},
            {"shadows", settings_.shadows},
            {"reproject", settings_.reproject},
            {"isovalues", isovalues_json()}}},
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
    if (auto refused = session->request_view({context_.defaults.width, context_.defaults.height, session->scene_}))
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
