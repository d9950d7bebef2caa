#include "util/progress.h"

#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <mutex>

#include "util/log.h"

namespace frameless::progress {
namespace {

using Clock = std::chrono::steady_clock;

// The newest task: what a Display shows.
std::mutex current_mutex;
std::shared_ptr<Task::State> current;

// What is on the screen, under draw_mutex: the task whose bar (or log lines) a Display began,
// so that the task's end finishes its line at once, before its caller prints anything more.
std::mutex draw_mutex;
const Task::State* on_screen = nullptr;
bool on_screen_terminal = false;

constexpr auto kQuiet = std::chrono::seconds(1);         // work shorter than this shows nothing
constexpr auto kRedraw = std::chrono::milliseconds(100); // a bar's frame
constexpr auto kLogEvery = std::chrono::seconds(5);      // a log line's interval
constexpr size_t kBarWidth = 30;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

int terminal_columns() {
  winsize w{};
  return ioctl(STDERR_FILENO, TIOCGWINSZ, &w) == 0 && w.ws_col > 20 ? int(w.ws_col) : 80;
}

// A bar's line, as wide as the terminal allows (one line, so that \r can redraw it).
void draw_bar(const Task::State& task, double seconds, const std::string& after, const char* end) {
  const size_t columns = size_t(terminal_columns() - 1);
  const size_t bare = std::string("frameless: ").size() + progress_line(task, seconds, 0).size() + after.size();
  const int bar = bare + 3 + 8 <= columns ? int(std::min<size_t>(kBarWidth, columns - bare - 3)) : 0;
  std::string text = "frameless: " + progress_line(task, seconds, bar) + after;
  if (text.size() > columns) text.resize(columns);
  std::fprintf(stderr, "\r\033[2K%s%s", text.c_str(), end);
  std::fflush(stderr);
}

std::string format_seconds(double s) {
  if (s < 60) return fmt::format("{:.0f} s", std::ceil(s));
  if (s < 3600) return fmt::format("{}m{:02d}s", int(s) / 60, int(s) % 60);
  return fmt::format("{}h{:02d}m", int(s) / 3600, int(s) % 3600 / 60);
}

}  // namespace

Task::Task(std::string what, uint64_t total, std::string unit) : state_(std::make_shared<State>()) {
  state_->what = std::move(what);
  state_->unit = std::move(unit);
  state_->total = std::max<uint64_t>(1, total);
  std::lock_guard lock(current_mutex);
  current = state_;
}

Task::~Task() {
  state_->finished = true;
  {
    std::lock_guard lock(current_mutex);
    if (current == state_) current.reset();
  }
  std::lock_guard lock(draw_mutex);
  if (on_screen != state_.get()) return;
  const double seconds = seconds_since(state_->start);
  if (on_screen_terminal)
    draw_bar(*state_, seconds, fmt::format(", done in {:.1f} s", seconds), "\n");
  else
    log::info("{}: done in {:.1f} s", state_->what, seconds);
  on_screen = nullptr;
}

void Task::add(uint64_t count) { state_->done.fetch_add(count, std::memory_order_relaxed); }
void Task::set(uint64_t done) { state_->done.store(done, std::memory_order_relaxed); }

std::string format_rate(double per_second, const std::string& unit) {
  if (per_second >= 1e6) return fmt::format("{:.2f} M {}/s", per_second * 1e-6, unit);
  if (per_second >= 1e3) return fmt::format("{:.1f} k {}/s", per_second * 1e-3, unit);
  return fmt::format("{:.0f} {}/s", per_second, unit);
}

std::string progress_line(const Task::State& s, double seconds, int bar_width) {
  const uint64_t done = std::min(s.done.load(std::memory_order_relaxed), s.total);
  const double fraction = double(done) / double(s.total);
  std::string line = s.what;
  if (bar_width > 0) {
    const int filled = int(fraction * bar_width);
    line += " [" + std::string(size_t(filled), '=') + (filled < bar_width ? ">" : "") +
            std::string(size_t(std::max(0, bar_width - filled - 1)), ' ') + "]";
  }
  line += fmt::format(" {:3.0f}%", 100.0 * fraction);
  if (seconds > 0 && done > 0) {
    const double rate = double(done) / seconds;
    if (!s.unit.empty()) line += ", " + format_rate(rate, s.unit);
    if (done < s.total) line += ", " + format_seconds(double(s.total - done) / rate) + " left";
  }
  return line;
}

Display::Display() : Display(isatty(STDERR_FILENO) == 1) {}

Display::Display(bool terminal) : terminal_(terminal), thread_([this] { run(); }) {}

Display::~Display() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  thread_.join();
  std::lock_guard lock(draw_mutex);
  if (on_screen && on_screen_terminal) std::fputs("\n", stderr);  // a bar left unfinished (the work failed)
  on_screen = nullptr;
}

void Display::run() {
  Clock::time_point last_log{};
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      // Between frames; a quick command's end is not held up by a frame's wait.
      if (wake_.wait_for(lock, kRedraw, [&] { return quit_; })) return;
    }
    std::shared_ptr<Task::State> task;
    {
      std::lock_guard lock(current_mutex);
      task = current;
    }
    if (task && Clock::now() - task->start >= kQuiet) {
      std::lock_guard lock(draw_mutex);
      if (!task->finished) {  // else its end has been written, or it never showed
        const double seconds = seconds_since(task->start);
        if (terminal_) {
          draw_bar(*task, seconds, "", "");
        } else if (on_screen != task.get() || Clock::now() - last_log >= kLogEvery) {
          log::info("{}", progress_line(*task, seconds, 0));
          last_log = Clock::now();
        }
        if (on_screen && on_screen != task.get() && on_screen_terminal) std::fputs("\n", stderr);
        on_screen = task.get();
        on_screen_terminal = terminal_;
      }
    }
  }
}

}  // namespace frameless::progress
