#pragma once
// Progress of long work (a scene's BVH build, generating millions of spheres, a still render),
// reported by the code doing it and shown by the command running it. Work reports through a
// Task wherever it is (any thread, a few atomics: free when nothing shows it); a command that
// wants it seen holds a Display while the work runs.
//
// A Display draws the newest task once it has run for a second: on a terminal (stderr a tty) a
// bar with the percentage, the rate and the time left, redrawn ten times a second and ended
// with a line saying how long it took; otherwise a log line every 5 s. Work done within a second
// shows nothing.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace frameless::progress {

class Task {
 public:
  // `unit` names what is counted ("rows", "spheres"; "" for a fraction with no rate worth
  // showing); `total` is how many there are (> 0).
  Task(std::string what, uint64_t total, std::string unit);
  ~Task();  // the work is over (done or not)
  Task(const Task&) = delete;
  Task& operator=(const Task&) = delete;

  void add(uint64_t count);  // any thread
  void set(uint64_t done);   // any thread

  struct State {
    std::string what, unit;
    uint64_t total = 1;
    std::atomic<uint64_t> done{0};
    std::atomic<bool> finished{false};
    std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  };

 private:
  std::shared_ptr<State> state_;
};

class Display {
 public:
  // terminal: draw a bar (true) or log lines (false); by default, whether stderr is a terminal.
  Display();
  explicit Display(bool terminal);
  ~Display();  // stops drawing (finishing a bar's line)
  Display(const Display&) = delete;
  Display& operator=(const Display&) = delete;

 private:
  void run();
  bool terminal_;
  std::mutex mutex_;
  std::condition_variable wake_;  // the destructor wakes the drawing thread at once
  bool quit_ = false;
  std::thread thread_;
};

// The line a Display shows for a task `seconds` into it: "building the BVH [=====>    ] 53%
// 2.1 M spheres/s, 4 s left" (bar_width 0: no bar, for log lines).
std::string progress_line(const Task::State& state, double seconds, int bar_width);
// A rate with the unit scaled to its size: "3.21 M rays/s", "41.5 k rays/s", "12 rays/s".
std::string format_rate(double per_second, const std::string& unit);

}  // namespace frameless::progress
