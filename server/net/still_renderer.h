#pragma once
// Stills that clients ask for ("render still at N samples per pixel" from their current view):
// rendered one at a time, on a thread of their own and one core, so that a still never takes the
// render threads from the interactive Views; it shares the machine with them as one more thread.
// The queue is bounded: one still renders and at most `max_waiting` wait, server-wide.
//
// submit() is called on the owner's (network) thread; each finished still is handed back there
// through `post`, PNG-encoded. A cancelled still is dropped without a word.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "render/still.h"
#include "scene/camera.h"
#include "scene/scene.h"

namespace frameless::net {

class StillRenderer {
 public:
  using Post = std::function<void(std::function<void()>)>;
  struct Request {
    std::shared_ptr<const Scene> scene;
    CameraSpec camera;
    StillSettings settings;  // its threads and progress are the renderer's
  };
  struct Result {
    StillResult still;
    std::vector<uint8_t> png;
  };
  using Done = std::function<void(Result)>;

  StillRenderer(Post post_to_owner, size_t max_waiting);
  ~StillRenderer();  // cancels every still, then joins
  StillRenderer(const StillRenderer&) = delete;
  StillRenderer& operator=(const StillRenderer&) = delete;

  // Queues a still and returns its progress (rows done; set cancel to drop it), or null when
  // `max_waiting` stills wait already.
  std::shared_ptr<StillProgress> submit(Request request, Done done);
  // Stills queued or rendering.
  size_t pending() const;

 private:
  struct Job {
    Request request;
    Done done;
    std::shared_ptr<StillProgress> progress;
  };
  void run();

  Post post_;
  size_t max_waiting_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<Job> jobs_;
  std::shared_ptr<StillProgress> running_;
  bool quit_ = false;
  std::thread thread_;
};

}  // namespace frameless::net
