#pragma once
// Errors in what a user gave us (scene files, command lines, output paths): one line that says
// where (file and JSON path) and what. Programmer errors are CHECKs, not UserErrors.

#include <stdexcept>
#include <string>

namespace frameless {

// Where in the user's input a problem is: a file and, inside it, a JSON pointer
// (RFC 6901, e.g. "/objects/3/radius") or a line:column for text that is not JSON yet.
struct InputLocation {
  std::string file;
  std::string json_path;

  std::string to_string() const {
    if (json_path.empty()) return file;
    return file + ": " + json_path;
  }
};

class UserError : public std::runtime_error {
 public:
  UserError(InputLocation where, const std::string& problem)
      : std::runtime_error(where.to_string() + ": " + problem), where_(std::move(where)), problem_(problem) {}
  explicit UserError(const std::string& problem) : std::runtime_error(problem), problem_(problem) {}

  const InputLocation& where() const { return where_; }
  const std::string& problem() const { return problem_; }

 private:
  InputLocation where_;
  std::string problem_;
};

// The exit code for every user error, so scripts can tell bad input from a crash.
inline constexpr int kUserErrorExitCode = 2;

}  // namespace frameless
