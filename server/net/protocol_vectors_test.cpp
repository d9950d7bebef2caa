// The shared golden vectors of proto/vectors/ (written from PROTOCOL.md by make_vectors.py),
// decoded here as the Python and JavaScript clients decode them in their own tests.

#include <gtest/gtest.h>
#include <zstd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "engine/view.h"
#include "net/session.h"
#include "net/delta.h"
#include "net/protocol.h"

namespace frameless::net {
namespace {

namespace fs = std::filesystem;
const fs::path kVectors = fs::path(FRAMELESS_SOURCE_DIR) / "proto" / "vectors";

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

nlohmann::json vectors() { return nlohmann::json::parse(read(kVectors / "vectors.json"))["vectors"]; }

// The rule make_vectors.py paints tiles with.
std::vector<uint8_t> expected_rgb(const nlohmann::json& v) {
  TileGrid grid(v["width"], v["height"], v["tile_size"]);
  std::vector<uint8_t> rgb;
  for (uint32_t t : v["tiles"].get<std::vector<uint32_t>>())
    for (int y = grid.y0(int(t)); y < grid.y0(int(t)) + grid.tile_height(int(t)); ++y)
      for (int x = grid.x0(int(t)); x < grid.x0(int(t)) + grid.tile_width(int(t)); ++x) {
        rgb.push_back(uint8_t((x * 6) % 256));
        rgb.push_back(uint8_t((y * 12) % 256));
        rgb.push_back(uint8_t((40 + 70 * int(t)) % 256));
      }
  return rgb;
}

void expect_geometry(const DeltaGeometry& g, const nlohmann::json& want) {
  ASSERT_EQ(g.cameras.size(), want["cameras"].size());
  for (size_t c = 0; c < g.cameras.size(); ++c)
    for (size_t k = 0; k < 12; ++k) EXPECT_EQ(g.cameras[c][k], want["cameras"][c][k].get<float>()) << c << " " << k;
  ASSERT_EQ(g.depth.size(), want["depth"].size());
  ASSERT_EQ(g.camera_of.size(), want["camera_of"].size());
  for (size_t i = 0; i < g.depth.size(); ++i) {
    const nlohmann::json& d = want["depth"][i];
    if (d.is_null()) {
      EXPECT_TRUE(std::isinf(g.depth[i])) << "pixel " << i;
    } else {
      EXPECT_EQ(g.depth[i], d.get<float>()) << "pixel " << i;
    }
    EXPECT_EQ(int(g.camera_of[i]), want["camera_of"][i].get<int>()) << "pixel " << i;
  }
}

TEST(ProtocolVectors, DeltasDecodeToWhatTheyDescribe) {
  int checked = 0;
  for (const auto& v : vectors()) {
    if (v["kind"] != "delta") continue;
    SCOPED_TRACE(v["file"].get<std::string>());
    std::string bytes = read(kVectors / v["file"].get<std::string>());
    DecodeResult r = decode_delta(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    ASSERT_TRUE(r.delta) << r.error;
    const Delta& d = *r.delta;
    EXPECT_EQ(to_string(d.encoding), v["encoding"].get<std::string>());
    EXPECT_EQ(d.sequence, v["sequence"].get<uint32_t>());
    EXPECT_EQ(d.camera_sequence, v["camera_sequence"].get<uint32_t>());
    EXPECT_EQ(d.camera_client_time, v["camera_client_time"].get<double>());
    EXPECT_EQ(d.oldest_camera_sequence, v["oldest_camera_sequence"].get<uint32_t>());
    EXPECT_EQ(d.oldest_camera_client_time, v["oldest_camera_client_time"].get<double>());
    EXPECT_EQ(d.server_time_ms, v["server_time_ms"].get<double>());
    EXPECT_EQ(d.width, v["width"].get<uint32_t>());
    EXPECT_EQ(d.tiles, v["tiles"].get<std::vector<uint32_t>>());
    std::vector<uint8_t> want = expected_rgb(v);
    ASSERT_EQ(d.rgb.size(), want.size());
    if (v["exact"]) {
      EXPECT_EQ(d.rgb, want);
    } else {
      double error = 0;
      for (size_t i = 0; i < want.size(); ++i) error += std::abs(int(d.rgb[i]) - int(want[i]));
      EXPECT_LE(error / double(want.size()), v["max_mean_error"].get<double>());
    }
    EXPECT_EQ(d.geometry.has_value(), v.contains("geometry"));
    if (d.geometry) expect_geometry(*d.geometry, v["geometry"]);
    ++checked;
  }
  EXPECT_EQ(checked, 5);
}

TEST(ProtocolVectors, TheEncoderWritesTheGeometryVectorsContentByteForByte) {
  for (const auto& v : vectors()) {
    if (v["file"] != "delta_geometry.bin") continue;
    Delta d;
    d.sequence = v["sequence"];
    d.camera_sequence = v["camera_sequence"];
    d.camera_client_time = v["camera_client_time"];
    d.oldest_camera_sequence = v["oldest_camera_sequence"];
    d.oldest_camera_client_time = v["oldest_camera_client_time"];
    d.server_time_ms = v["server_time_ms"];
    d.width = v["width"];
    d.height = v["height"];
    d.tiles = v["tiles"].get<std::vector<uint32_t>>();
    d.rgb = expected_rgb(v);
    DeltaGeometry g;
    for (const auto& c : v["geometry"]["cameras"]) g.cameras.push_back(c.get<std::array<float, 12>>());
    for (const auto& depth : v["geometry"]["depth_traced"])
      g.depth.push_back(depth.is_null() ? HUGE_VALF : depth.get<float>());
    g.camera_of = v["geometry"]["camera_of"].get<std::vector<uint8_t>>();
    const size_t cameras = g.cameras.size();
    d.geometry = std::move(g);
    std::vector<uint8_t> encoded = encode_delta(d);
    std::string want = read(kVectors / "delta_geometry.bin");
    // Byte for byte up to the geometry's zstd frame (header, tiles, cameras, scale), and the
    // frame's content byte for byte: two zstd libraries may compress the same content differently.
    const size_t frame_at = kDeltaHeaderBytes + 4 * d.tiles.size() + 4 + 48 * cameras + 4;
    uint32_t encoded_length = 0, want_length = 0;
    std::memcpy(&encoded_length, &encoded[36], 4);
    std::memcpy(&want_length, &want[36], 4);
    ASSERT_GE(encoded.size(), frame_at);
    ASSERT_GE(want.size(), frame_at);
    EXPECT_EQ(std::string(encoded.begin() + 40, encoded.begin() + long(frame_at)), want.substr(40, frame_at - 40));
    EXPECT_EQ(std::string(encoded.begin(), encoded.begin() + 36), want.substr(0, 36));
    auto content = [](const uint8_t* frame, size_t size) {
      std::vector<uint8_t> out(size_t(ZSTD_getFrameContentSize(frame, size)));
      EXPECT_FALSE(ZSTD_isError(ZSTD_decompress(out.data(), out.size(), frame, size)));
      return out;
    };
    const auto* want_bytes = reinterpret_cast<const uint8_t*>(want.data());
    EXPECT_EQ(content(&encoded[frame_at], encoded_length - (frame_at - kDeltaHeaderBytes - 4 * d.tiles.size())),
              content(want_bytes + frame_at, want_length - (frame_at - kDeltaHeaderBytes - 4 * d.tiles.size())));
    // And the payload after it.
    EXPECT_EQ(std::string(encoded.end() - long(d.rgb.size()), encoded.end()), want.substr(want.size() - d.rgb.size()));
    return;
  }
  FAIL() << "delta_geometry.bin not described";
}

TEST(ProtocolVectors, TheEncoderWritesTheRawVectorByteForByte) {
  for (const auto& v : vectors()) {
    if (v["file"] != "delta_raw.bin") continue;
    Delta d;
    d.encoding = Encoding::raw;
    d.sequence = v["sequence"];
    d.camera_sequence = v["camera_sequence"];
    d.camera_client_time = v["camera_client_time"];
    d.oldest_camera_sequence = v["oldest_camera_sequence"];
    d.oldest_camera_client_time = v["oldest_camera_client_time"];
    d.server_time_ms = v["server_time_ms"];
    d.width = v["width"];
    d.height = v["height"];
    d.tile_size = v["tile_size"];
    d.tiles = v["tiles"].get<std::vector<uint32_t>>();
    d.rgb = expected_rgb(v);
    std::vector<uint8_t> encoded = encode_delta(d);
    std::string want = read(kVectors / "delta_raw.bin");
    EXPECT_EQ(std::string(encoded.begin(), encoded.end()), want);
    // zstd and jpeg round-trip through our own decoder.
    for (Encoding e : {Encoding::zstd, Encoding::jpeg}) {
      d.encoding = e;
      std::vector<uint8_t> bytes = encode_delta(d, 95);
      DecodeResult r = decode_delta(bytes.data(), bytes.size());
      ASSERT_TRUE(r.delta) << r.error;
      EXPECT_EQ(r.delta->tiles, d.tiles);
      if (e == Encoding::zstd) {
        EXPECT_EQ(r.delta->rgb, d.rgb);
      }
    }
    return;
  }
  FAIL() << "delta_raw.bin not described";
}

TEST(ProtocolVectors, BadDeltasAreRefused) {
  int checked = 0;
  for (const auto& v : vectors()) {
    if (v["kind"] != "bad_delta") continue;
    std::string bytes = read(kVectors / v["file"].get<std::string>());
    DecodeResult r = decode_delta(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    EXPECT_FALSE(r.delta) << v["file"];
    EXPECT_FALSE(r.error.empty());
    ++checked;
  }
  EXPECT_EQ(checked, 8);
}

TEST(ProtocolVectors, ClientMessagesParseOrAreRefusedNamingTheField) {
  int checked = 0;
  for (const auto& v : vectors()) {
    if (v["kind"] != "client_message") continue;
    SCOPED_TRACE(v["file"].get<std::string>());
    auto parsed = parse_client_message(read(kVectors / v["file"].get<std::string>()));
    if (v["outcome"] == "ok") {
      EXPECT_TRUE(std::holds_alternative<ClientMessage>(parsed));
    } else {
      ASSERT_TRUE(std::holds_alternative<ProtocolError>(parsed));
      const ProtocolError& e = std::get<ProtocolError>(parsed);
      EXPECT_EQ(to_string(e.kind), v["outcome"].get<std::string>());
      EXPECT_EQ(e.field, v["field"].is_null() ? "" : v["field"].get<std::string>()) << e.message;
    }
    ++checked;
  }
  EXPECT_EQ(checked, 19);
}

TEST(ProtocolVectors, FirstMessagesThatFailTheirChecksCloseWithWhatFailed) {
  // The server closes a connection whose first message it refuses (PROTOCOL.md, "Handshake"):
  // what the parser decides is checked here, the rest (the frame type, the size, UTF-8, the
  // version and the order) live in tests/service against the server.
  int parsed_here = 0, total = 0;
  for (const auto& v : vectors()) {
    if (v["kind"] != "handshake") continue;
    ++total;
    SCOPED_TRACE(v["file"].get<std::string>());
    const std::string reason = v["reason"];
    if (v["frame"] != "text" || v["close"] == 1009 || reason.empty()) continue;
    auto parsed = parse_client_message(read(kVectors / v["file"].get<std::string>()));
    if (v["close"] == 1007) {
      ASSERT_TRUE(std::holds_alternative<ProtocolError>(parsed));
      EXPECT_EQ(std::get<ProtocolError>(parsed).kind, ProtocolError::Kind::invalid_json);
      EXPECT_NE(std::get<ProtocolError>(parsed).message.find(reason), std::string::npos);
      ++parsed_here;
    } else if (reason.rfind("hello: ", 0) == 0) {
      ASSERT_TRUE(std::holds_alternative<ProtocolError>(parsed));
      const ProtocolError& e = std::get<ProtocolError>(parsed);
      EXPECT_EQ(e.for_type, "hello");
      EXPECT_NE(e.message.find(reason), std::string::npos) << e.message;
      ++parsed_here;
    } else {
      EXPECT_TRUE(std::holds_alternative<ClientMessage>(parsed)) << "refused by the session's rules, not the parser";
    }
  }
  EXPECT_EQ(total, 11);
  EXPECT_EQ(parsed_here, 6);
}

TEST(ProtocolDocument, ViewMemoryIsWhatTheServerCounts) {
  // PROTOCOL.md's bytes a pixel, both modes, against the budget's own figure at two sizes.
  std::ifstream in(fs::path(FRAMELESS_SOURCE_DIR) / "proto" / "PROTOCOL.md");
  std::stringstream text;
  text << in.rdbuf();
  const std::string doc = text.str();
  const std::string sentence = "A session of W x H pixels takes ";
  const size_t at = doc.find(sentence);
  ASSERT_NE(at, std::string::npos);
  int frameless = 0, sync = 0;
  ASSERT_EQ(std::sscanf(doc.c_str() + at + sentence.size(), "%d W H bytes in frameless mode and %d W H in sync mode",
                        &frameless, &sync),
            2);
  for (auto [w, h] : {std::pair{128, 128}, std::pair{3840, 2160}})
    for (auto [mode, per_pixel] : {std::pair{engine::Mode::frameless, frameless}, std::pair{engine::Mode::sync, sync}}) {
      const double counted = double(Session::memory_bytes(mode, w, h) - 64 * 1024) / (double(w) * h);
      EXPECT_NEAR(counted, per_pixel, 0.5) << w << "x" << h << " " << engine::to_string(mode);
    }
}

TEST(ProtocolVectors, SceneAndStillMessagesCarryTheirFields) {
  auto scene = parse_client_message(read(kVectors / "client_scene.json"));
  ASSERT_TRUE(std::holds_alternative<ClientMessage>(scene));
  EXPECT_EQ(std::get<SceneMessage>(std::get<ClientMessage>(scene)).name, "bouncing");
  auto still = parse_client_message(read(kVectors / "client_still.json"));
  ASSERT_TRUE(std::holds_alternative<ClientMessage>(still));
  EXPECT_EQ(std::get<StillMessage>(std::get<ClientMessage>(still)).samples, 16);
  auto err = [](const std::string& text) {
    auto r = parse_client_message(text);
    return std::holds_alternative<ProtocolError>(r) ? std::get<ProtocolError>(r).field : "(parsed)";
  };
  // A scene is named, never given by path; samples are bounded.
  for (const char* name : {"/etc/passwd", "a/b", "x y", "", "a\\b", "\\\\host"})
    EXPECT_EQ(err(nlohmann::json{{"type", "scene"}, {"name", name}}.dump()), "name") << name;
  EXPECT_EQ(err(nlohmann::json{{"type", "scene"}, {"name", std::string(65, 'a')}}.dump()), "name");
  EXPECT_EQ(err(R"({"type":"scene","name":7})"), "name");
  EXPECT_EQ(err(R"({"type":"scene"})"), "name");
  EXPECT_EQ(err(R"({"type":"still","samples":257})"), "samples");
  EXPECT_EQ(err(R"({"type":"still","samples":1.5})"), "samples");
  EXPECT_EQ(err(R"({"type":"still","samples":4,"width":9})"), "width");
}

TEST(ProtocolVectors, TheStillMessageIsMagicLengthMetadataPng) {
  nlohmann::json v;
  for (const auto& each : vectors())
    if (each["kind"] == "still") v = each;
  ASSERT_FALSE(v.is_null());
  std::string bytes = read(kVectors / "still.bin");
  ASSERT_GT(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 4), std::string(kStillMagic, 4));
  uint32_t length = uint32_t(uint8_t(bytes[4])) | uint32_t(uint8_t(bytes[5])) << 8 | uint32_t(uint8_t(bytes[6])) << 16 |
                    uint32_t(uint8_t(bytes[7])) << 24;
  std::string metadata = bytes.substr(8, length);
  EXPECT_EQ(nlohmann::json::parse(metadata), v["metadata"]);
  std::string png = bytes.substr(8 + length);
  EXPECT_EQ(png.size(), v["png_bytes"].get<size_t>());
  EXPECT_EQ(png.substr(0, 4), "\x89PNG");
  std::vector<uint8_t> built = still_message(metadata, std::vector<uint8_t>(png.begin(), png.end()));
  EXPECT_EQ(std::string(built.begin(), built.end()), bytes);
}

// The server builds its messages with exactly the members the vectors (and PROTOCOL.md) give.
std::set<std::string> keys(const nlohmann::json& j) {
  std::set<std::string> k;
  for (const auto& [key, value] : j.items()) k.insert(key);
  return k;
}

nlohmann::json vector_message(const std::string& file) { return nlohmann::json::parse(read(kVectors / file)); }

TEST(ProtocolVectors, ServerMessagesHaveTheMembersOfTheVectors) {
  CameraSpec spec;
  nlohmann::json forwarded = camera_json(spec, 5);
  forwarded["from_other"] = true;  // as Session::set_camera forwards it
  EXPECT_EQ(keys(forwarded), keys(vector_message("server_camera.json"))) << forwarded;
  nlohmann::json session_settings = {{"type", "settings"}, {"alpha", 1.0}, {"jitter", false}, {"shadows", true},
                                     {"reproject", true}, {"isovalues", {0.5}}, {"width", 64}, {"height", 48}};
  nlohmann::json settings = client_settings_json(session_settings, DeltaFormat{Encoding::jpeg, 75, false});
  EXPECT_EQ(keys(settings), keys(vector_message("server_settings.json"))) << settings;
  EXPECT_EQ(keys(error_message("limit", "m", "width", "settings")), keys(vector_message("server_error_limit.json")));
  EXPECT_EQ(keys(error_message("bad_field", "m", "fov", "camera")), keys(vector_message("server_error.json")));
  EXPECT_EQ(keys(error_message("bad_field", "m", "name", "scene")), keys(vector_message("server_error_scene.json")));
  EXPECT_EQ(keys(error_message("bad_field", "m", "isovalues", "settings")),
            keys(vector_message("server_error_isovalues.json")));
}

TEST(ProtocolVectors, HelloCarriesAToken) {
  auto parsed = parse_client_message(read(kVectors / "client_hello_token.json"));
  ASSERT_TRUE(std::holds_alternative<ClientMessage>(parsed));
  const auto& hello = std::get<HelloMessage>(std::get<ClientMessage>(parsed));
  EXPECT_EQ(hello.token.value_or(""), "0123456789abcdef");
  auto camera = parse_client_message(read(kVectors / "client_camera_no_time.json"));
  ASSERT_TRUE(std::holds_alternative<ClientMessage>(camera));
  EXPECT_EQ(std::get<CameraMessage>(std::get<ClientMessage>(camera)).time, 0.0) << "time is optional, 0 by default";
}

TEST(Protocol, CameraFieldsAreChecked) {
  auto err = [](const char* text) {
    auto r = parse_client_message(text);
    return std::holds_alternative<ProtocolError>(r) ? std::get<ProtocolError>(r) : ProtocolError{};
  };
  EXPECT_EQ(err(R"({"type":"camera","seq":1,"eye":[0,0,0],"look_at":[0,0,0],"up":[0,1,0],"fov":40})").field, "look_at");
  EXPECT_EQ(err(R"({"type":"camera","seq":1,"eye":[0,0,5],"look_at":[0,0,0],"up":[0,0,0],"fov":40})").field, "up");
  EXPECT_EQ(err(R"({"type":"camera","seq":0,"eye":[0,0,5],"look_at":[0,0,0],"up":[0,1,0],"fov":40})").field, "seq");
  EXPECT_EQ(err(R"({"type":"settings","width":64})").kind, ProtocolError::Kind::bad_field);
  EXPECT_EQ(err("NaN").kind, ProtocolError::Kind::invalid_json);
  EXPECT_EQ(err("\"text\"").kind, ProtocolError::Kind::invalid_json);
  EXPECT_TRUE(valid_session_name("demo-1_a.b"));
  EXPECT_FALSE(valid_session_name(""));
  EXPECT_FALSE(valid_session_name("a b"));
  EXPECT_FALSE(valid_session_name(std::string(65, 'a')));
}

}  // namespace
}  // namespace frameless::net
