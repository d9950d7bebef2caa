#pragma once
// The files the service serves over HTTP: a fixed list of URL paths, each mapped to one file of
// the browser client (or of an npm package it imports), read into memory once at start-up.
//
// A request's path is only ever looked up in this list, never joined to a folder, so no
// request text can name another file: absolute paths, `..`, encoded forms, symlinks and
// special files are all simply "not in the list". Files that are links, not regular, or over
// kMaxFileBytes are refused at start-up and answered 404.

#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace frameless::net {

struct StaticFile {
  std::string content_type;
  std::string body;
};

// One entry of the list: the URL path, and the file under a root folder that it serves.
struct StaticRoute {
  std::string_view url_path;   // "/js/app.js"
  std::string_view root;       // "web" (client/web) or "vendor" (node_modules)
  std::string_view file;       // path under that root
};

// The browser client's files: every module index.html loads, and fzstd from node_modules.
extern const std::vector<StaticRoute> kStaticRoutes;

class StaticFiles {
 public:
  static constexpr size_t kMaxFileBytes = 4 * 1024 * 1024;

  StaticFiles() = default;
  // Reads every route's file; a file that is missing or refused is logged once and left out.
  static StaticFiles load(const std::string& web_root, const std::string& vendor_root,
                          const std::vector<StaticRoute>& routes = kStaticRoutes);

  // The file for a request path (without its query), or nullptr.
  const StaticFile* find(std::string_view url_path) const;
  size_t size() const { return files_.size(); }
  // Problems found at load time, one line each ("/js/app.js: not a regular file").
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::map<std::string, StaticFile, std::less<>> files_;
  std::vector<std::string> problems_;
};

// The Content-Type for a file name, by its extension.
const char* content_type_for(std::string_view file_name);

}  // namespace frameless::net
