#include "net/static_files.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

namespace frameless::net {
namespace {

namespace fs = std::filesystem;

struct TempTree {
  fs::path root = fs::temp_directory_path() / fs::path("frameless_static_" + std::to_string(::getpid()));
  TempTree() { fs::create_directories(root / "web" / "js"); fs::create_directories(root / "vendor"); }
  ~TempTree() { fs::remove_all(root); }
  void write(const fs::path& rel, const std::string& text) { std::ofstream(root / rel) << text; }
};

TEST(StaticFiles, OnlyListedPathsAreServed) {
  TempTree t;
  t.write("web/index.html", "<html>");
  t.write("web/js/app.js", "app");
  t.write("web/secret.txt", "secret");
  std::vector<StaticRoute> routes = {{"/", "web", "index.html"}, {"/js/app.js", "web", "js/app.js"}};
  StaticFiles files = StaticFiles::load((t.root / "web").string(), (t.root / "vendor").string(), routes);
  EXPECT_TRUE(files.problems().empty());
  ASSERT_NE(files.find("/"), nullptr);
  EXPECT_EQ(files.find("/")->body, "<html>");
  EXPECT_EQ(files.find("/")->content_type, "text/html; charset=utf-8");
  ASSERT_NE(files.find("/js/app.js"), nullptr);
  EXPECT_EQ(files.find("/js/app.js")->content_type, "text/javascript; charset=utf-8");
  for (const char* path : {"/secret.txt", "//etc/passwd", "/etc/passwd", "///etc/passwd", "/vendor//etc/passwd",
                           "/js/../secret.txt", "/js/app.js/", "/%2e%2e/secret.txt", "/js//app.js", "/JS/app.js",
                           "", "//proc/self/environ", "/./js/app.js"})
    EXPECT_EQ(files.find(path), nullptr) << path;
}

TEST(StaticFiles, LinksSpecialAndHugeFilesAreRefused) {
  TempTree t;
  t.write("web/real.js", "x");
  fs::create_symlink("/etc/passwd", t.root / "web" / "link.js");
  ASSERT_EQ(::mkfifo((t.root / "web" / "fifo.js").c_str(), 0600), 0);
  {
    std::ofstream big(t.root / "web" / "big.js");
    big.seekp(StaticFiles::kMaxFileBytes + 1);
    big << 'x';
  }
  std::vector<StaticRoute> routes = {{"/real.js", "web", "real.js"},
                                     {"/link.js", "web", "link.js"},
                                     {"/fifo.js", "web", "fifo.js"},
                                     {"/big.js", "web", "big.js"},
                                     {"/missing.js", "web", "missing.js"},
                                     {"/dir", "web", "js"}};
  StaticFiles files = StaticFiles::load((t.root / "web").string(), "", routes);
  EXPECT_NE(files.find("/real.js"), nullptr);
  for (const char* path : {"/link.js", "/fifo.js", "/big.js", "/missing.js", "/dir"}) EXPECT_EQ(files.find(path), nullptr) << path;
  EXPECT_EQ(files.problems().size(), 5u);
  for (const auto& p : files.problems()) std::cout << "  refused: " << p << "\n";
}

TEST(StaticFiles, TheBrowserClientIsComplete) {
  // Every module of client/web/js is listed, so the page never asks for a file that 404s.
  std::set<std::string> listed;
  for (const StaticRoute& r : kStaticRoutes)
    if (r.root == "web") listed.insert(std::string(r.file));
  for (const auto& entry : fs::directory_iterator(fs::path(FRAMELESS_SOURCE_DIR) / "client" / "web" / "js"))
    EXPECT_TRUE(listed.count("js/" + entry.path().filename().string())) << entry.path() << " is not in kStaticRoutes";
  StaticFiles files = StaticFiles::load(std::string(FRAMELESS_SOURCE_DIR) + "/client/web", "");
  EXPECT_NE(files.find("/"), nullptr);
  EXPECT_NE(files.find("/js/app.js"), nullptr);
}

}  // namespace
}  // namespace frameless::net
