#pragma once
// Sessions: the clients of one session share a View (camera, settings, framebuffer); any of them
// may steer and the newest message wins. Different sessions get Views of their own, rendered by
// the Engine's one thread pool. A session ends when its last client leaves.
//
// A session's View is built off the network thread (ViewBuilder): a new session, or a new
// resolution, becomes visible to its clients through SessionClient::view_ready() once built.
// The session keeps its camera and settings itself, so messages that arrive meanwhile are kept
// and applied to the View it gets. Every View is counted against one memory budget before it is
// built, and sessions are limited in number.
//
// Runs on the network thread only: no locks. Views and the Engine are safe to use from it.

#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <variant>

#include "engine/engine.h"
#include "net/delta_stream.h"
#include "net/protocol.h"
#include "net/view_builder.h"
#include "scene/scene_catalog.h"

namespace frameless::net {

// What a session needs from each of its clients (a WebSocket connection, or a test double).
class SessionClient {
 public:
  virtual ~SessionClient() = default;
  // The session's View is ready: its first, or a new one after a resolution change. The client
  // (re)starts on it and is sent the session's hello.
  virtual void view_ready() = 0;
  // Another client's camera, as the server forwards it. Only the newest matters: a client may
  // replace one it has not sent yet.
  virtual void peer_camera(const nlohmann::json& camera) = 0;
  // The session's settings after any client changed them (this one included); newest matters.
  virtual void settings_changed(const nlohmann::json& settings) = 0;
};

struct SessionDefaults {
  engine::Mode mode = engine::Mode::frameless;
  int width = 1280;
  int height = 720;
  engine::ViewSettings settings;
  // Frameless pixel distribution (serve --chunk-size, --chunk-order).
  int chunk_size = 256;
  bool reshuffle_each_pass = false;
  bool coarse_while_moving = false;  // serve --coarse-while-moving
};

// Bytes that all Views may take together; sessions reserve before they build.
class ViewMemoryBudget {
 public:
  explicit ViewMemoryBudget(size_t limit) : limit_(limit) {}
  bool reserve(size_t bytes) {
    if (bytes > limit_ - used_) return false;
    used_ += bytes;
    return true;
  }
  void release(size_t bytes) { used_ -= bytes; }
  size_t used() const { return used_; }
  size_t limit() const { return limit_; }

 private:
  size_t limit_, used_ = 0;
};

// What every session is made with.
struct SessionContext {
  engine::Engine& engine;
  const SceneCatalog& scenes;  // new sessions start with its first
  ViewBuilder& builder;
  ViewMemoryBudget& budget;
  SessionDefaults defaults;
};

class Session : public std::enable_shared_from_this<Session> {
 public:
  // Memory a session of this size takes: its View and its clients' shared tile cache.
  static size_t memory_bytes(engine::Mode mode, int width, int height);

  // Use SessionRegistry::join; the session has reserved memory_bytes() of the budget already.
  Session(std::string name, SessionContext& context);
  ~Session();  // retires the View and gives its memory back

  const std::string& name() const { return name_; }
  bool ready() const { return view_ != nullptr; }
  // Null until the first View is built.
  const std::shared_ptr<engine::View>& view() const { return view_; }
  // The session's clients read changed tiles through one cache, build their deltas against one
  // snapshot of chunk versions (taken at most every kSnapshotInterval) and share the deltas
  // that come out the same. Only once ready().
  TileCache& tile_cache() { return tile_cache_; }
  SharedDeltas& shared_deltas() { return shared_deltas_; }
  const ChunkSnapshot& snapshot();
  static constexpr std::chrono::milliseconds kSnapshotInterval{8};
  const std::set<SessionClient*>& clients() const { return clients_; }

  // A client joins. Each View built from now on is announced by view_ready(); when the session
  // is ready() already, the client starts on its View itself.
  void join(SessionClient* client) { clients_.insert(client); }
  void leave(SessionClient* client);

  // Applies a client's camera; returns the session-wide sequence it got. The others get it
  // through peer_camera().
  uint32_t set_camera(SessionClient* from, const CameraMessage& camera);
  // Applies the session's part of a settings message (alpha, jitter, shadows, size) and tells
  // every client through settings_changed(). A new size is built off the network thread; when
  // it does not fit the memory budget it is refused (the rest still applies) and the reason
  // returned.
  std::optional<std::string> apply_settings(const SettingsMessage& settings);
  // What is wrong with isovalues for the session's scene (their count, a value outside its
  // volume's samples, a scene switch under way), as an error code and message; apply_settings
  // takes only isovalues that passed.
  struct Refusal {
    std::string code;
    std::string path;  // the JSON pointer in the settings message: /isovalues or /isovalues/N
    std::string message;
  };
  std::optional<Refusal> isovalues_problem(const std::vector<float>& isovalues) const;
  // Switches to the catalog's scene of this name at the same size, from that scene's camera;
  // every client gets a new hello once its View is built. Why not, when no scene has the name
  // or the View does not fit the memory budget.
  std::optional<std::string> switch_scene(const std::string& name);
  // The scene of the View shown; only once ready().
  const SceneCatalog::Entry& scene() const { return *scene_of_view_; }
  const engine::ViewSettings& settings() const { return settings_; }
  nlohmann::json settings_json() const;
  nlohmann::json isovalues_json() const;  // the isovalues the View shows, one per volume
  nlohmann::json hello_json() const;  // the server hello, less the per-client members
  uint64_t rendered_pixels() const;   // by every View this session has had
  uint64_t rendered_rays() const;
  size_t reserved_bytes() const { return reserved_bytes_; }
  // Whether a View is being built (a new session, or a new size).
  bool building() const { return building_.has_value(); }

 private:
  friend class SessionRegistry;
  // What a View is built of: a size and a scene.
  struct ViewRequest {
    int width = 0, height = 0;
    const SceneCatalog::Entry* scene = nullptr;
    bool operator==(const ViewRequest&) const = default;
  };
  // Reserves memory for a View of this size and scene and builds it (after the one being built,
  // if any); the reason when it does not fit the budget.
  std::optional<std::string> request_view(const ViewRequest& request);
  void view_built(std::shared_ptr<engine::View> view, const ViewRequest& request);
  size_t request_bytes(const ViewRequest& r) const { return memory_bytes(mode_, r.width, r.height); }
  std::pair<int, int> current_size() const;  // of the newest request
  void reset_tile_cache();

  std::string name_;
  SessionContext& context_;
  engine::Mode mode_;
  const SceneCatalog::Entry* scene_;                    // of the newest request (shown, built or wanted)
  const SceneCatalog::Entry* scene_of_view_ = nullptr;  // of the View shown
  bool switching_scene_ = false;  // a new scene is being built: cameras for the old one are dropped
  engine::CameraState camera_;
  engine::ViewSettings settings_;
  std::shared_ptr<engine::View> view_;
  // The View being built, and a newer one asked for meanwhile (built after it, never both).
  std::optional<ViewRequest> building_, wanted_;
  size_t view_bytes_ = 0;      // of the View shown
  size_t reserved_bytes_ = 0;  // of every View this session holds or builds
  uint64_t pixels_of_replaced_views_ = 0, rays_of_replaced_views_ = 0;
  uint32_t camera_sequence_ = 0;
  std::set<SessionClient*> clients_;
  TileCache tile_cache_;
  SharedDeltas shared_deltas_;
  ChunkSnapshot snapshot_;
  uint64_t snapshot_ids_ = 0;
  std::chrono::steady_clock::time_point snapshot_time_{};
};

class SessionRegistry {
 public:
  SessionRegistry(SessionContext context, size_t max_sessions) : context_(context), max_sessions_(max_sessions) {}

  // The named session, made if it does not exist (an empty name makes a private one), with the
  // client joined; or why none can be made (the session limit, the memory budget).
  std::variant<std::shared_ptr<Session>, std::string> join(const std::string& name, SessionClient* client);
  void leave(const std::shared_ptr<Session>& session, SessionClient* client);
  size_t size() const { return sessions_.size(); }
  size_t max_sessions() const { return max_sessions_; }
  const ViewMemoryBudget& budget() const { return context_.budget; }
  // Pixel updates and rays of every View of every session, ended ones included.
  uint64_t rendered_pixels() const;
  uint64_t rendered_rays() const;

 private:
  SessionContext context_;
  size_t max_sessions_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  uint64_t private_counter_ = 0;
  uint64_t pixels_of_ended_sessions_ = 0;
  uint64_t rays_of_ended_sessions_ = 0;
};

}  // namespace frameless::net
