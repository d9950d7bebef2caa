#pragma once
// Sessions: the clients of one session share a View (camera, settings, framebuffer); any of them
// may steer and the newest message wins. Different sessions get Views of their own, rendered by
// the Engine's one thread pool. A session ends when its last client leaves.
//
// Runs on the network thread only: no locks. Views and the Engine are safe to use from it.

#include <chrono>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "engine/engine.h"
#include "net/delta_stream.h"
#include "net/protocol.h"

namespace frameless::net {

// What a session needs from each of its clients (a WebSocket connection, or a test double).
class SessionClient {
 public:
  virtual ~SessionClient() = default;
  virtual void send_json(const nlohmann::json& message) = 0;
  // The session's View was replaced (a new resolution): start over on it.
  virtual void view_replaced() = 0;
};

struct SessionDefaults {
  engine::Mode mode = engine::Mode::frameless;
  int width = 1280;
  int height = 720;
  engine::ViewSettings settings;
};

class Session {
 public:
  Session(std::string name, engine::Engine& engine, std::shared_ptr<const Scene> scene, const SessionDefaults& d);
  ~Session();  // removes the View from the Engine

  const std::string& name() const { return name_; }
  const std::shared_ptr<engine::View>& view() const { return view_; }
  // The session's clients read changed tiles through one cache, build their deltas against one
  // snapshot of chunk versions (taken at most every kSnapshotInterval) and share the deltas
  // that come out the same.
  TileCache& tile_cache() { return tile_cache_; }
  SharedDeltas& shared_deltas() { return shared_deltas_; }
  const ChunkSnapshot& snapshot();
  static constexpr std::chrono::milliseconds kSnapshotInterval{8};
  const std::set<SessionClient*>& clients() const { return clients_; }

  void join(SessionClient* client) { clients_.insert(client); }
  void leave(SessionClient* client) { clients_.erase(client); }

  // Applies a client's camera; returns the session-wide sequence it got. Others are told.
  uint32_t set_camera(SessionClient* from, const CameraMessage& camera);
  // Applies the session part of a settings message (alpha, jitter, shadows, size).
  void apply_settings(const SettingsMessage& settings);
  nlohmann::json settings_json() const;
  nlohmann::json hello_json() const;  // the server hello, less the per-client members
  uint64_t rendered_pixels() const;   // by every View this session has had

 private:
  void reset_tile_cache();

  std::string name_;
  engine::Engine& engine_;
  std::shared_ptr<const Scene> scene_;
  engine::Mode mode_;
  std::shared_ptr<engine::View> view_;
  uint64_t pixels_of_replaced_views_ = 0;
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
  SessionRegistry(engine::Engine& engine, std::shared_ptr<const Scene> scene, SessionDefaults defaults)
      : engine_(engine), scene_(std::move(scene)), defaults_(defaults) {}

  // The named session, made if it does not exist; an empty name makes a private one.
  std::shared_ptr<Session> join(const std::string& name, SessionClient* client);
  void leave(const std::shared_ptr<Session>& session, SessionClient* client);
  size_t size() const { return sessions_.size(); }
  // Pixel updates of every View of every session, ended ones included.
  uint64_t rendered_pixels() const;
  uint64_t rendered_rays() const;

 private:
  engine::Engine& engine_;
  std::shared_ptr<const Scene> scene_;
  SessionDefaults defaults_;
  std::map<std::string, std::shared_ptr<Session>> sessions_;
  uint64_t private_counter_ = 0;
  uint64_t pixels_of_ended_sessions_ = 0;
  uint64_t rays_of_ended_sessions_ = 0;
};

}  // namespace frameless::net
