#include "util/isolated_call.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>
#include <new>

namespace frameless {
namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif

// The child's reply: one status byte ('=' result, '!' user error, 'M' out of memory), then the
// payload.
bool write_all(int fd, const char* data, size_t size) {
  while (size > 0) {
    ssize_t n = ::write(fd, data, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    data += n;
    size -= size_t(n);
  }
  return true;
}

[[noreturn]] void child(int out, const std::function<std::string()>& work, const IsolationLimits& limits) {
  // What the library prints on its way down (Assimp's "ai_assert failure ...") is not ours to
  // show: the parent says what happened in one line.
  int null = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
  if (null >= 0) ::dup2(null, STDERR_FILENO), ::dup2(null, STDOUT_FILENO);
  // A crash ends the child by its signal, so the parent can name it, whatever handlers the
  // parent had (a sanitizer's, which would turn it into an exit code).
  for (int sig : {SIGSEGV, SIGBUS, SIGABRT, SIGFPE, SIGILL}) ::signal(sig, SIG_DFL);
  if (!kSanitized) {
    rlimit as{limits.address_space_bytes, limits.address_space_bytes};
    ::setrlimit(RLIMIT_AS, &as);
  }
  rlimit core{0, 0};  // a crash here is expected input, not worth a core file
  ::setrlimit(RLIMIT_CORE, &core);
  std::string reply;
  try {
    reply = "=";  // appended, not "=" + work(): GCC 12 warns falsely (-Wrestrict) on the operator
    reply += work();
  } catch (const UserError& e) {
    reply = "!" + e.problem();
  } catch (const std::bad_alloc&) {
    reply = "M";
  } catch (const std::exception& e) {
    reply = std::string("!") + e.what();
  }
  bool ok = write_all(out, reply.data(), reply.size());
  ::_exit(ok ? 0 : 3);
}

}  // namespace

std::string call_isolated(const std::function<std::string()>& work, const InputLocation& where,
                          const std::string& what, const IsolationLimits& limits) {
  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0) throw UserError(where, fmt::format("{}: cannot make a pipe", what));
  std::fflush(nullptr);
  pid_t pid = ::fork();
  if (pid < 0) {
    ::close(pipe_fds[0]);
    ::close(pipe_fds[1]);
    throw UserError(where, fmt::format("{}: cannot start the loader: {}", what, std::strerror(errno)));
  }
  if (pid == 0) {
    ::close(pipe_fds[0]);
    child(pipe_fds[1], work, limits);
  }
  ::close(pipe_fds[1]);
  std::string reply;
  bool timed_out = false, too_big = false;
  const auto deadline = std::chrono::steady_clock::now() + limits.time;
  char buffer[1 << 16];
  for (;;) {
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd p{pipe_fds[0], POLLIN, 0};
    int ready = ::poll(&p, 1, int(std::min<long long>(left.count(), 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    ssize_t n = ::read(pipe_fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the child is done (or died)
    if (reply.size() + size_t(n) > limits.result_bytes + 1) {
      too_big = true;
      break;
    }
    reply.append(buffer, size_t(n));
  }
  ::close(pipe_fds[0]);
  if (timed_out || too_big) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timed_out)
    throw UserError(where, fmt::format("{}: the loader took longer than {} s and was stopped", what,
                                       limits.time.count() / 1000.0));
  if (too_big) throw UserError(where, fmt::format("{}: the result is larger than {} bytes", what, limits.result_bytes));
  if (WIFSIGNALED(status))
    throw UserError(where, fmt::format("{}: the loader crashed on this file (signal {}, {})", what, WTERMSIG(status),
                                       strsignal(WTERMSIG(status))));
  if (reply.empty() || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw UserError(where, fmt::format("{}: the loader failed on this file", what));
  if (reply[0] == 'M') throw UserError(where, fmt::format("{}: the loader ran out of memory", what));
  if (reply[0] == '!') throw UserError(where, reply.substr(1));
  return reply.substr(1);
}

}  // namespace frameless
