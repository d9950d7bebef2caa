// Sessions on the SessionClient seam: joining and leaving, private names, Views built off the
// calling thread and replaced on a resize (coalesced), cameras and settings told to the right
// clients, and the session and memory limits.
#include "net/session.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <condition_variable>
#include <mutex>

#include "formats/scene_file.h"
#include "util/json_reader.h"

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<const Scene> scene() { return shared_builtin_scene(); }

// The built-in scene as "default", and as "wide" seen from another camera.
const SceneCatalog& catalog() {
  static const SceneCatalog c = [] {
    SceneCatalog c;
    c.add("default", "<built-in scene>", scene());
    nlohmann::json wide = parse_json_text(kBuiltinSceneJson, "wide.json");
    wide["name"] = "the wide one";
    wide["camera"]["fov"] = 70;
    c.add("wide", "wide.json", std::make_shared<Scene>(load_scene_json(wide, "wide.json", ".")));
    nlohmann::json volume = parse_json_text(R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
      "materials": {"m": {"type": "diffuse"}},
      "objects": [{"type": "volume", "generate": {"shape": "sphere_distance", "samples": 9}, "isovalue": 0.5,
                   "material": "m"}]})", "volume.json");
    c.add("volume", "volume.json", std::make_shared<Scene>(load_scene_json(volume, "volume.json", ".")));
    return c;
  }();
  return c;
}

// Stands in for the network thread: what the builder posts waits here until the test runs it.
class OwnerThread {
 public:
  ViewBuilder::Post post() {
    return [this](std::function<void()> f) {
      std::lock_guard lock(mutex_);
      posted_.push_back(std::move(f));
      cv_.notify_all();
    };
  }
  // Runs posted callbacks until `done` holds (or fails the test after 60 s).
  void run_until(const std::function<bool()>& done) {
    auto deadline = std::chrono::steady_clock::now() + 60s;
    while (!done()) {
      std::unique_lock lock(mutex_);
      ASSERT_TRUE(cv_.wait_until(lock, deadline, [&] { return !posted_.empty(); })) << "nothing was posted in time";
      auto f = std::move(posted_.front());
      posted_.erase(posted_.begin());
      lock.unlock();
      f();
    }
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<std::function<void()>> posted_;
};

struct FakeClient : SessionClient {
  std::vector<std::pair<int, int>> views;  // the size of each View announced
  std::vector<nlohmann::json> cameras, settings;
  std::shared_ptr<Session> session;
  void view_ready() override { views.push_back({session->view()->width(), session->view()->height()}); }
  void peer_camera(const nlohmann::json& c) override { cameras.push_back(c); }
  void settings_changed(const nlohmann::json& s) override { settings.push_back(s); }
};

struct SessionTest : ::testing::Test {
  engine::Engine engine{1};
  OwnerThread owner;
  ViewBuilder builder{engine, owner.post()};
  ViewMemoryBudget budget{size_t(1) << 30};
  SessionDefaults defaults{engine::Mode::frameless, 32, 24, {}};
  std::unique_ptr<SessionRegistry> registry =
      std::make_unique<SessionRegistry>(SessionContext{engine, catalog(), builder, budget, defaults}, 4);

  std::shared_ptr<Session> join(FakeClient& c, const std::string& name) {
    auto joined = registry->join(name, &c);
    EXPECT_TRUE(std::holds_alternative<std::shared_ptr<Session>>(joined))
        << (std::holds_alternative<std::string>(joined) ? std::get<std::string>(joined) : "");
    c.session = std::get<std::shared_ptr<Session>>(joined);
    if (c.session->ready()) c.view_ready();
    return c.session;
  }
  void wait_idle() {
    owner.run_until([&] {
      for (auto* s : live) if (s->building()) return false;
      return true;
    });
  }
  std::vector<Session*> live;
};

TEST_F(SessionTest, ClientsOfANameShareOneSessionAndItEndsWithTheLast) {
  FakeClient a, b, c;
  auto sa = join(a, "demo");
  auto sb = join(b, "demo");
  EXPECT_EQ(sa, sb);
  EXPECT_EQ(registry->size(), 1u);
  live = {sa.get()};
  wait_idle();
  // Both were told once, at the default size, when the View was built.
  EXPECT_EQ(a.views, (std::vector<std::pair<int, int>>{{32, 24}}));
  EXPECT_EQ(b.views, a.views);
  // A client joining a ready session starts at once, and is not announced twice.
  auto sc = join(c, "demo");
  EXPECT_EQ(c.views.size(), 1u);
  EXPECT_EQ(sa->clients().size(), 3u);
  EXPECT_EQ(engine.view_count(), 1u);
  registry->leave(sa, &a);
  registry->leave(sa, &b);
  EXPECT_EQ(registry->size(), 1u);
  live.clear();
  registry->leave(sa, &c);
  EXPECT_EQ(registry->size(), 0u);
  a.session.reset(), b.session.reset(), c.session.reset(), sa.reset(), sb.reset(), sc.reset();
  EXPECT_EQ(budget.used(), 0u) << "the ended session gave its memory back";
  // The View is retired on the builder's thread.
  for (auto until = std::chrono::steady_clock::now() + 30s; engine.view_count() && std::chrono::steady_clock::now() < until;)
    std::this_thread::yield();
  EXPECT_EQ(engine.view_count(), 0u);
}

TEST_F(SessionTest, EmptyNamesArePrivateSessions) {
  FakeClient a, b;
  auto sa = join(a, "");
  auto sb = join(b, "");
  EXPECT_NE(sa, sb);
  EXPECT_NE(sa->name(), sb->name());
  EXPECT_EQ(sa->name().find('#'), 0u) << "a name no client can ask for: " << sa->name();
  EXPECT_FALSE(valid_session_name(sa->name()));
  live = {sa.get(), sb.get()};
  wait_idle();
}

TEST_F(SessionTest, CamerasGoToTheOthersAndSettingsToEveryone) {
  FakeClient a, b;
  auto s = join(a, "x");
  join(b, "x");
  live = {s.get()};
  wait_idle();
  CameraMessage cam;
  cam.seq = 7;
  cam.spec = scene()->camera;
  cam.spec.fov_degrees = 33;
  EXPECT_EQ(s->set_camera(&a, cam), 1u);
  EXPECT_EQ(s->set_camera(&a, cam), 2u);
  EXPECT_TRUE(a.cameras.empty());
  ASSERT_EQ(b.cameras.size(), 2u);
  EXPECT_EQ(b.cameras[1]["seq"], 2) << "the session's sequence: " << b.cameras[1];
  EXPECT_EQ(b.cameras[1]["from_other"], true);
  EXPECT_FALSE(b.cameras[1].contains("time"));
  EXPECT_EQ(s->view()->camera().spec.fov_degrees, 33.0f);
  SettingsMessage m;
  m.alpha = 0.5f;
  m.jitter = true;
  EXPECT_FALSE(s->apply_settings(m));
  ASSERT_EQ(a.settings.size(), 1u);
  ASSERT_EQ(b.settings.size(), 1u);
  EXPECT_EQ(a.settings[0], b.settings[0]);
  EXPECT_EQ(a.settings[0]["alpha"], 0.5);
  EXPECT_EQ(s->view()->settings().jitter, true);
  // A float alpha goes out as the decimal that was asked for, not its float's long expansion.
  m.alpha = 0.1f;
  EXPECT_FALSE(s->apply_settings(m));
  EXPECT_EQ(a.settings.back()["alpha"].dump(), "0.1");
}

TEST_F(SessionTest, AResizeReplacesTheViewOnceAndKeepsCameraAndSettings) {
  FakeClient a, b;
  auto s = join(a, "r");
  join(b, "r");
  live = {s.get()};
  wait_idle();
  std::shared_ptr<engine::View> first = s->view();
  CameraMessage cam;
  cam.seq = 1;
  cam.spec = scene()->camera;
  cam.spec.eye.x += 1;
  // Three sizes asked for in a row: the first is built, the middle one skipped, the last shown.
  for (auto [w, h] : {std::pair{48, 32}, std::pair{40, 40}, std::pair{64, 16}}) {
    SettingsMessage m;
    m.width = w, m.height = h;
    EXPECT_FALSE(s->apply_settings(m));
  }
  s->set_camera(&a, cam);  // while building: kept for the new View
  EXPECT_EQ(s->view(), first) << "the old View streams on while the new one is built";
  wait_idle();
  EXPECT_EQ(a.views.back(), (std::pair{64, 16}));
  EXPECT_EQ(b.views, a.views);
  EXPECT_LE(a.views.size(), 3u) << "at most the first, one built meanwhile and the last";
  EXPECT_EQ(s->view()->camera().spec.eye.x, cam.spec.eye.x);
  EXPECT_EQ(s->settings_json()["width"], 64);
  EXPECT_EQ(budget.used(), s->reserved_bytes());
  EXPECT_EQ(budget.used(), Session::memory_bytes(engine::Mode::frameless, 64, 16));
}

TEST_F(SessionTest, ASceneSwitchRebuildsAtTheSameSizeFromTheNewScenesCamera) {
  FakeClient a, b;
  auto s = join(a, "sw");
  join(b, "sw");
  live = {s.get()};
  wait_idle();
  EXPECT_EQ(s->hello_json()["scene"]["name"], "default");
  EXPECT_EQ(s->hello_json()["scenes"], (nlohmann::json{"default", "wide", "volume"}));
  SettingsMessage m;
  m.width = 40, m.height = 20;
  EXPECT_FALSE(s->apply_settings(m));
  EXPECT_FALSE(s->switch_scene("wide"));
  // Until the new scene is shown, cameras meant for the old one are dropped.
  CameraMessage cam;
  cam.seq = 1;
  cam.spec = scene()->camera;
  cam.spec.fov_degrees = 12;
  s->set_camera(&a, cam);
  EXPECT_TRUE(b.cameras.empty());
  wait_idle();
  EXPECT_EQ(&s->view()->scene(), catalog().find("wide")->scene.get());
  EXPECT_EQ(a.views.back(), (std::pair{40, 20})) << "the size asked for before the switch";
  EXPECT_EQ(b.views.back(), a.views.back());
  nlohmann::json hello = s->hello_json();
  EXPECT_EQ(hello["scene"]["name"], "wide");
  EXPECT_EQ(hello["scene"]["title"], "the wide one");
  EXPECT_EQ(hello["camera"]["fov"], 70.0) << hello["camera"];
  EXPECT_EQ(hello["scene"]["camera"]["fov"], 70.0);
  EXPECT_EQ(s->view()->camera().spec.fov_degrees, 70.0f);
  // Now cameras steer the new scene.
  s->set_camera(&a, cam);
  EXPECT_EQ(s->view()->camera().spec.fov_degrees, 12.0f);
  EXPECT_EQ(b.cameras.size(), 1u);
  EXPECT_EQ(budget.used(), Session::memory_bytes(engine::Mode::frameless, 40, 20));
  // Unknown names (and anything path-like) are refused with what is served, the session unchanged.
  for (std::string bad : {"wid", "../scenes/default.json", "/etc/passwd", ""}) {
    auto why = s->switch_scene(bad);
    ASSERT_TRUE(why) << bad;
    EXPECT_NE(why->find("default, wide, volume"), std::string::npos) << *why;
  }
  EXPECT_NE(s->switch_scene("wid")->find("did you mean \"wide\""), std::string::npos);
  EXPECT_FALSE(s->building());
  // Switching back and forth many times while building builds at most two Views at once.
  for (int i = 0; i < 20; ++i) EXPECT_FALSE(s->switch_scene(i % 2 ? "wide" : "default"));
  EXPECT_LE(budget.used(), 3 * Session::memory_bytes(engine::Mode::frameless, 40, 20));
  wait_idle();
  EXPECT_EQ(s->hello_json()["scene"]["name"], "wide");
  EXPECT_EQ(budget.used(), Session::memory_bytes(engine::Mode::frameless, 40, 20));
}

TEST_F(SessionTest, IsovaluesAreTheSessionsCheckedAgainstItsSceneAndResetBySwitching) {
  FakeClient a;
  auto s = join(a, "iso");
  live = {s.get()};
  wait_idle();
  EXPECT_EQ(s->hello_json()["scene"]["volumes"], nlohmann::json::array()) << "the built-in scene has none";
  EXPECT_EQ(s->isovalues_problem({0.5f})->code, "bad_field");
  EXPECT_FALSE(s->isovalues_problem({})) << "no volumes, no isovalues";
  EXPECT_FALSE(s->switch_scene("volume"));
  EXPECT_EQ(s->isovalues_problem({0.5f})->code, "bad_state") << "while the new scene is built";
  wait_idle();
  nlohmann::json hello = s->hello_json();
  ASSERT_EQ(hello["scene"]["volumes"].size(), 1u) << hello["scene"];
  EXPECT_EQ(hello["scene"]["volumes"][0]["min"], 0.0);
  EXPECT_NEAR(hello["scene"]["volumes"][0]["max"].get<double>(), std::sqrt(3.0), 1e-6);
  EXPECT_EQ(hello["scene"]["volumes"][0]["isovalue"], 0.5);
  EXPECT_EQ(hello["settings"]["isovalues"], nlohmann::json{0.5});
  auto problem = s->isovalues_problem({0.5f, 0.6f});
  ASSERT_TRUE(problem);
  EXPECT_EQ(problem->message, "2 isovalues, but the scene \"volume\" has 1 volumes");
  problem = s->isovalues_problem({2.5f});
  ASSERT_TRUE(problem);
  EXPECT_EQ(problem->path, "/isovalues/0");
  EXPECT_EQ(problem->message, "2.5 is outside volume 0's values [0, 1.7320508]");
  EXPECT_FALSE(s->isovalues_problem({0.25f}));
  SettingsMessage m;
  m.isovalues = std::vector<float>{0.25f};
  a.settings.clear();
  EXPECT_FALSE(s->apply_settings(m));
  EXPECT_EQ(s->view()->settings().isovalues[0], 0.25f) << "the View renders it";
  ASSERT_EQ(a.settings.size(), 1u);
  EXPECT_EQ(a.settings[0]["isovalues"], nlohmann::json{0.25});
  // A switch away and back starts from the scene's own isovalue.
  EXPECT_FALSE(s->switch_scene("default"));
  wait_idle();
  EXPECT_EQ(s->settings_json()["isovalues"], nlohmann::json::array());
  EXPECT_FALSE(s->switch_scene("volume"));
  wait_idle();
  EXPECT_EQ(s->settings_json()["isovalues"], nlohmann::json{0.5});
  EXPECT_TRUE(std::isnan(s->view()->settings().isovalues[0]));
}

TEST_F(SessionTest, SessionAndMemoryLimitsRefuseWithAReason) {
  FakeClient c[5];
  for (int i = 0; i < 4; ++i) live.push_back(join(c[i], fmt::format("s{}", i)).get());
  auto refused = registry->join("s4", &c[4]);
  ASSERT_TRUE(std::holds_alternative<std::string>(refused));
  EXPECT_NE(std::get<std::string>(refused).find("--max-sessions"), std::string::npos) << std::get<std::string>(refused);
  // An existing session may still be joined.
  join(c[4], "s0");
  wait_idle();
  // A resize beyond the budget keeps the old size and says why.
  SettingsMessage m;
  m.width = 3840, m.height = 2160;
  m.alpha = 0.25f;
  ViewMemoryBudget small(Session::memory_bytes(engine::Mode::frameless, 32, 24) * 5);
  SessionRegistry tight(SessionContext{engine, catalog(), builder, small, defaults}, 10);
  FakeClient t;
  auto joined = tight.join("t", &t);
  auto st = std::get<std::shared_ptr<Session>>(joined);
  t.session = st;
  live.push_back(st.get());
  wait_idle();
  auto why = st->apply_settings(m);
  ASSERT_TRUE(why);
  EXPECT_NE(why->find("--max-view-memory"), std::string::npos) << *why;
  EXPECT_EQ(st->settings_json()["alpha"], 0.25) << "the rest of the message still applies";
  wait_idle();
  EXPECT_EQ(st->view()->width(), 32);
  EXPECT_EQ(small.used(), Session::memory_bytes(engine::Mode::frameless, 32, 24));
  tight.leave(st, &t);
  st.reset(), t.session.reset(), joined = std::string();
  EXPECT_EQ(small.used(), 0u);
}

}  // namespace
}  // namespace frameless::net
