#include "formats/guarded_io.h"

#include <assimp/MemoryIOWrapper.h>
#include <algorithm>
#include <cctype>
#include <string_view>

#include "formats/ply_header.h"
#include "util/input_file.h"
#include "util/user_error.h"

namespace frameless {

bool GuardedIOSystem::Exists(const char* file) const {
  std::error_code ec;
  return inside_folder(file) && std::filesystem::is_regular_file(file, ec);
}

Assimp::IOStream* GuardedIOSystem::Open(const char* file, const char* mode) {
  if (std::string_view(mode).find_first_of("wa+") != std::string_view::npos || !inside_folder(file)) return nullptr;
  try {
    auto bytes = std::make_unique<std::string>(read_input_file(file, kMaxMeshFileBytes - read_, {file, ""}, "mesh file"));
    if (bytes->rfind("ply", 0) == 0) {
      if (std::string problem = find_ply_header_problem(*bytes); !problem.empty()) {
        problem_ = problem;
        return nullptr;
      }
    }
    read_ += bytes->size();
    auto* stream = new Assimp::MemoryIOStream(reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size());
    buffers_.push_back(std::move(bytes));
    return stream;
  } catch (const UserError& e) {
    problem_ = e.problem();
    return nullptr;
  }
}

void GuardedIOSystem::Close(Assimp::IOStream* stream) { delete stream; }

bool GuardedIOSystem::inside_folder(const char* file) const {
  std::error_code ec;
  std::filesystem::path p = std::filesystem::weakly_canonical(file, ec);
  if (ec) return false;
  auto rel = p.lexically_relative(folder_);
  return !rel.empty() && *rel.begin() != "..";
}

bool has_extension(const std::string& path, std::span<const std::string_view> extensions) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = char(std::tolower(static_cast<unsigned char>(c)));
  return std::find(extensions.begin(), extensions.end(), extension) != extensions.end();
}

}  // namespace frameless
