#include "net/static_files.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <fmt/format.h>

#include <cerrno>
#include <cstring>

namespace frameless::net {
namespace {

// Reads a regular file that is not a link, at most `limit` bytes. O_NOFOLLOW refuses a link
// as the last component; fstat on the opened descriptor decides "regular" for what was opened,
// so a file swapped between a check and the open cannot slip through. O_NONBLOCK keeps a FIFO
// from blocking the open.
std::string read_regular_file(const std::string& path, size_t limit) {
  int fd = ::open(path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(errno == ELOOP ? "a symbolic link" : std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw std::runtime_error("not a regular file");
  }
  if (size_t(st.st_size) > limit) {
    ::close(fd);
    throw std::runtime_error(fmt::format("{} bytes, over the limit of {}", st.st_size, limit));
  }
  std::string body(size_t(st.st_size), '\0');
  size_t done = 0;
  while (done < body.size()) {
    ssize_t n = ::read(fd, body.data() + done, body.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += size_t(n);
  }
  ::close(fd);
  body.resize(done);
  return body;
}

}  // namespace

const std::vector<StaticRoute> kStaticRoutes = {
    {"/", "web", "index.html"},
    {"/index.html", "web", "index.html"},
    {"/style.css", "web", "style.css"},
    {"/js/app.js", "web", "js/app.js"},
    {"/js/transport.js", "web", "js/transport.js"},
    {"/js/stream_client.js", "web", "js/stream_client.js"},
    {"/js/protocol.js", "web", "js/protocol.js"},
    {"/js/display.js", "web", "js/display.js"},
    {"/js/camera_controls.js", "web", "js/camera_controls.js"},
    {"/vendor/fzstd/esm/index.mjs", "vendor", "fzstd/esm/index.mjs"},
};

const char* content_type_for(std::string_view name) {
  auto ends = [&](std::string_view ext) { return name.size() >= ext.size() && name.substr(name.size() - ext.size()) == ext; };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js") || ends(".mjs")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".json")) return "application/json";
  if (ends(".png")) return "image/png";
  if (ends(".svg")) return "image/svg+xml";
  return "application/octet-stream";
}

StaticFiles StaticFiles::load(const std::string& web_root, const std::string& vendor_root,
                              const std::vector<StaticRoute>& routes) {
  StaticFiles files;
  for (const StaticRoute& route : routes) {
    const std::string& root = route.root == "vendor" ? vendor_root : web_root;
    std::string path = root + "/" + std::string(route.file);
    try {
      if (root.empty()) throw std::runtime_error("no folder configured");
      files.files_.emplace(std::string(route.url_path),
                           StaticFile{content_type_for(route.file), read_regular_file(path, kMaxFileBytes)});
    } catch (const std::exception& e) {
      files.problems_.push_back(fmt::format("{} ({}): {}", route.url_path, path, e.what()));
    }
  }
  return files;
}

const StaticFile* StaticFiles::find(std::string_view url_path) const {
  auto it = files_.find(url_path);
  return it == files_.end() ? nullptr : &it->second;
}

}  // namespace frameless::net
