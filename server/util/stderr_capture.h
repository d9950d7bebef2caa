#pragma once
// Holds back what a C library writes to stderr (libpng's "libpng error: ...", decoder warnings)
// while a user's file is decoded, so a bad file still gives one line: the library's words are
// then part of our message, or dropped. Single-threaded use (loading, before render threads).

#include <string>

namespace frameless {

class StderrCapture {
 public:
  StderrCapture();
  ~StderrCapture();  // restores stderr
  StderrCapture(const StderrCapture&) = delete;
  StderrCapture& operator=(const StderrCapture&) = delete;

  // Restores stderr and returns what was written meanwhile (at most 4 KiB of it).
  std::string release();

 private:
  int saved_ = -1;
  int file_ = -1;
};

}  // namespace frameless
