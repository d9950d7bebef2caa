#pragma once
// Reading a file a user named (a scene, mesh, sphere set, patch file, NURBS file or image): it
// must be a regular file (not a FIFO, device or directory, which could block or never end) no
// larger than a cap, and it is read into memory whole, so no parser ever waits on a file.
// Problems are UserErrors at the given location.

#include <cstddef>
#include <string>
#include <string_view>

#include "util/user_error.h"

namespace frameless {

// Caps on what one input file may be, by kind.
inline constexpr size_t kMaxSceneFileBytes = size_t(64) << 20;      // scene and NURBS JSON
inline constexpr size_t kMaxMeshFileBytes = size_t(1) << 30;        // each file a mesh loader reads
inline constexpr size_t kMaxSphereSetFileBytes = size_t(8) << 30;   // FLSPHR01 files
inline constexpr size_t kMaxPatchFileBytes = size_t(256) << 20;     // .bpt
inline constexpr size_t kMaxImageFileBytes = size_t(512) << 20;     // texture images

// An opened input file, checked: regular, within its cap. `what` names it in messages
// ("mesh file", "sphere set").
class InputFile {
 public:
  // links: whether a symbolic link as the last component is followed (a user's scene may link
  // its files; the service's own file list never does).
  enum class Links { follow, refuse };
  InputFile(const std::string& path, size_t max_bytes, const InputLocation& where, std::string_view what,
            Links links = Links::follow);
  ~InputFile();
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  size_t size() const { return size_; }
  // Reads exactly `bytes` at the current position, or throws (the file is shorter).
  void read(void* out, size_t bytes);
  // Everything from the current position to the end.
  std::string read_rest();

 private:
  std::string path_, what_;
  InputLocation where_;
  int fd_ = -1;
  size_t size_ = 0, position_ = 0;
};

// The whole file.
std::string read_input_file(const std::string& path, size_t max_bytes, const InputLocation& where,
                            std::string_view what, InputFile::Links links = InputFile::Links::follow);
// Checks that the file is regular and within the cap, for a library that opens files by name;
// returns its size.
size_t check_input_file(const std::string& path, size_t max_bytes, const InputLocation& where, std::string_view what);

}  // namespace frameless
