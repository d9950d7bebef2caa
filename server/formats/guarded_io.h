#pragma once
// The one way Assimp reads files (formats/mesh_file, formats/model_file): only regular files,
// within the model's own folder, each read whole into memory (no parser waits on a FIFO or
// reads /dev/zero), no more bytes in all than one model may have, and PLY headers checked
// first (Assimp's PLY reader loops forever on some malformed ones).

#include <assimp/IOSystem.hpp>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace frameless {

class GuardedIOSystem : public Assimp::IOSystem {
 public:
  explicit GuardedIOSystem(std::filesystem::path folder) : folder_(std::move(folder)) {}

  bool Exists(const char* file) const override;
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char* file, const char* mode) override;
  void Close(Assimp::IOStream* stream) override;

  // Why the last refused file was refused (empty: none was).
  const std::string& problem() const { return problem_; }

 private:
  bool inside_folder(const char* file) const;

  std::filesystem::path folder_;
  std::vector<std::unique_ptr<std::string>> buffers_;
  size_t read_ = 0;
  std::string problem_;
};

// Whether the file's extension (any case) is one of these.
bool has_extension(const std::string& path, std::span<const std::string_view> extensions);

}  // namespace frameless
