#pragma once
// Builds and retires Views on a thread of its own. A View of a large image takes hundreds of
// MiB and a noticeable time to lay out, and removing one waits for the render threads to let
// go of it: neither may stall the network thread, which streams to every other client.
//
// build() and retire() are called on the owner's (network) thread; each built View is handed
// back there through `post`, in the order the builds were asked for.

#include <condition_variable>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "engine/engine.h"

namespace frameless::net {

class ViewBuilder {
 public:
  using Post = std::function<void(std::function<void()>)>;
  using Built = std::function<void(std::shared_ptr<engine::View>)>;

  ViewBuilder(engine::Engine& engine, Post post_to_owner);
  ~ViewBuilder();  // finishes what is queued (retired Views are removed and freed), then joins
  ViewBuilder(const ViewBuilder&) = delete;
  ViewBuilder& operator=(const ViewBuilder&) = delete;

  // Makes a View (it starts rendering at once) and posts done(view) to the owner's thread.
  void build(std::shared_ptr<const Scene> scene, const engine::ViewConfig& config, Built done);
  // Stops rendering the View and frees it, off the owner's thread.
  void retire(std::shared_ptr<engine::View> view);
  // Jobs queued or running (a figure for tests and metrics).
  size_t pending() const;

 private:
  void run();

  engine::Engine& engine_;
  Post post_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> jobs_;
  size_t running_ = 0;
  bool quit_ = false;
  std::thread thread_;
};

}  // namespace frameless::net
