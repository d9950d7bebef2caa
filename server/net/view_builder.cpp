#include "net/view_builder.h"

namespace frameless::net {

ViewBuilder::ViewBuilder(engine::Engine& engine, Post post_to_owner)
    : engine_(engine), post_(std::move(post_to_owner)), thread_([this] { run(); }) {}

ViewBuilder::~ViewBuilder() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

void ViewBuilder::build(std::shared_ptr<const Scene> scene, const engine::ViewConfig& config, Built done) {
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back([this, scene = std::move(scene), config, done = std::move(done)]() mutable {
      std::shared_ptr<engine::View> view = engine_.create_view(std::move(scene), config);
      post_([done = std::move(done), view = std::move(view)]() mutable { done(std::move(view)); });
    });
  }
  wake_.notify_one();
}

void ViewBuilder::retire(std::shared_ptr<engine::View> view) {
  if (!view) return;
  {
    std::lock_guard lock(mutex_);
    jobs_.push_back([this, view = std::move(view)]() mutable {
      engine_.remove_view(view);
      view.reset();  // the last reference, most often: the View's memory is freed here
    });
  }
  wake_.notify_one();
}

size_t ViewBuilder::pending() const {
  std::lock_guard lock(mutex_);
  return jobs_.size() + running_;
}

void ViewBuilder::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return quit_ || !jobs_.empty(); });
    if (jobs_.empty()) return;  // quit, and nothing left to do
    std::function<void()> job = std::move(jobs_.front());
    jobs_.pop_front();
    ++running_;
    lock.unlock();
    job();
    job = nullptr;
    lock.lock();
    --running_;
  }
}

}  // namespace frameless::net
