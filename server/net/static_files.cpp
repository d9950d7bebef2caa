#include "net/static_files.h"

#include <fmt/format.h>

#include "util/input_file.h"

namespace frameless::net {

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
    {"/js/warp.js", "web", "js/warp.js"},
    {"/js/camera_prediction.js", "web", "js/camera_prediction.js"},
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
      if (root.empty()) throw UserError("no folder configured");
      // Read once, now: links, FIFOs, devices and oversized files are refused here, not served.
      std::string body = read_input_file(path, kMaxFileBytes, {path, ""}, "file", InputFile::Links::refuse);
      files.files_.emplace(std::string(route.url_path), StaticFile{content_type_for(route.file), std::move(body)});
    } catch (const UserError& e) {
      files.problems_.push_back(fmt::format("{} ({}): {}", route.url_path, path, e.problem()));
    }
  }
  return files;
}

const StaticFile* StaticFiles::find(std::string_view url_path) const {
  auto it = files_.find(url_path);
  return it == files_.end() ? nullptr : &it->second;
}

}  // namespace frameless::net
