#include "util/isolated_call.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>

namespace frameless {
namespace {

using namespace std::chrono_literals;

std::string problem_of(const std::function<std::string()>& work, IsolationLimits limits = {}) {
  try {
    call_isolated(work, {"scene.json", "/objects/0/file"}, "mesh \"x\"", limits);
  } catch (const UserError& e) {
    EXPECT_EQ(e.where().json_path, "/objects/0/file");
    return e.problem();
  }
  return "";
}

TEST(IsolatedCall, TheResultComesBackWhole) {
  std::string big(3 << 20, 'x');
  big[12345] = '\0';
  EXPECT_EQ(call_isolated([&] { return big; }, {}, "work"), big);
  EXPECT_EQ(call_isolated([] { return std::string(); }, {}, "work"), "");
}

TEST(IsolatedCall, ErrorsCrashesAndHangsBecomeOneLine) {
  EXPECT_EQ(problem_of([]() -> std::string { throw UserError({"in.ply", ""}, "face 3 names vertex 9"); }),
            "face 3 names vertex 9");
  std::string crash = problem_of([]() -> std::string { std::abort(); });
  EXPECT_NE(crash.find("crashed on this file (signal 6"), std::string::npos) << crash;
  std::string segv = problem_of([]() -> std::string {
    std::raise(SIGSEGV);
    return "";
  });
  EXPECT_NE(segv.find("signal 11"), std::string::npos) << segv;
  IsolationLimits quick;
  quick.time = 300ms;
  std::string hang = problem_of(
      []() -> std::string {
        for (;;) ::pause();
      },
      quick);
  EXPECT_NE(hang.find("longer than 0.3 s"), std::string::npos) << hang;
  std::string exited = problem_of([]() -> std::string { ::_exit(7); });
  EXPECT_NE(exited.find("failed on this file"), std::string::npos) << exited;
}

}  // namespace
}  // namespace frameless
