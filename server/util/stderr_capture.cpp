#include "util/stderr_capture.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>

namespace frameless {

StderrCapture::StderrCapture() {
  std::fflush(stderr);
  char name[] = "/tmp/frameless-stderr-XXXXXX";
  file_ = ::mkstemp(name);
  if (file_ < 0) return;  // nothing held back; the library writes to stderr as before
  ::unlink(name);
  saved_ = ::dup(STDERR_FILENO);
  if (saved_ < 0 || ::dup2(file_, STDERR_FILENO) < 0) {
    if (saved_ >= 0) ::close(saved_);
    ::close(file_);
    saved_ = file_ = -1;
  }
}

std::string StderrCapture::release() {
  if (saved_ < 0) return "";
  std::fflush(stderr);
  ::dup2(saved_, STDERR_FILENO);
  ::close(saved_);
  saved_ = -1;
  std::string text(4096, '\0');
  ssize_t n = ::pread(file_, text.data(), text.size(), 0);
  ::close(file_);
  file_ = -1;
  text.resize(n > 0 ? size_t(n) : 0);
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
  return text;
}

StderrCapture::~StderrCapture() { release(); }

}  // namespace frameless
