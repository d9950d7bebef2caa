#pragma once
// The scenes a server serves, by name. Clients switch their session's scene by naming one of
// these; a name is never a path, so no client can make the server open a file.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene.h"

namespace frameless {

class SceneCatalog {
 public:
  struct Entry {
    std::string name;    // 1 to 64 of A-Za-z0-9_.-, unique in the catalog
    std::string source;  // the file it came from, or "<built-in scene>"
    std::shared_ptr<const Scene> scene;
  };

  // Throws UserError naming `source` when the name is not a valid scene name or is taken.
  void add(std::string name, std::string source, std::shared_ptr<const Scene> scene);

  // The entry of this name, or null.
  const Entry* find(std::string_view name) const;
  // Why no scene of this name is served, with the nearest name when one is close.
  std::string unknown_name_problem(std::string_view name) const;
  const std::vector<Entry>& entries() const { return entries_; }
  std::vector<std::string> names() const;
  // The scene new sessions start with: the first added.
  const Entry& first() const { return entries_.front(); }
  size_t size() const { return entries_.size(); }

 private:
  std::vector<Entry> entries_;
};

}  // namespace frameless
