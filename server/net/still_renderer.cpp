#include "net/still_renderer.h"

#include "image/image.h"

namespace frameless::net {

StillRenderer::StillRenderer(Post post_to_owner, size_t max_waiting)
    : post_(std::move(post_to_owner)), max_waiting_(max_waiting), thread_([this] { run(); }) {}

StillRenderer::~StillRenderer() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
    for (Job& j : jobs_) j.progress->cancel = true;
    if (running_) running_->cancel = true;
  }
  wake_.notify_all();
  thread_.join();
}

std::shared_ptr<StillProgress> StillRenderer::submit(Request request, Done done) {
  auto progress = std::make_shared<StillProgress>();
  {
    std::lock_guard lock(mutex_);
    // Stills of clients that left hold no place in the queue.
    std::erase_if(jobs_, [](const Job& j) { return j.progress->cancel.load(); });
    if (jobs_.size() >= max_waiting_) return nullptr;
    jobs_.push_back({std::move(request), std::move(done), progress});
  }
  wake_.notify_one();
  return progress;
}

size_t StillRenderer::pending() const {
  std::lock_guard lock(mutex_);
  return jobs_.size() + (running_ ? 1 : 0);
}

void StillRenderer::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return quit_ || !jobs_.empty(); });
    if (quit_) return;
    Job job = std::move(jobs_.front());
    jobs_.pop_front();
    running_ = job.progress;
    lock.unlock();
    if (!job.progress->cancel) {
      StillSettings settings = job.request.settings;
      settings.threads = 1;
      settings.progress = job.progress.get();
      Result result{render_still(*job.request.scene, job.request.camera, settings), {}};
      if (!result.still.cancelled) {
        result.png = encode_png(result.still.image);
        result.still.image = Image();  // the PNG is what goes on; the floats are freed here
        post_([done = std::move(job.done), result = std::move(result)]() mutable { done(std::move(result)); });
      }
    }
    lock.lock();
    running_.reset();
  }
}

}  // namespace frameless::net
