#include "net/protocol.h"

#include <fmt/format.h>

#include "scene/scene_state.h"
#include "util/client_name.h"
#include "util/json_reader.h"

namespace frameless::net {
namespace {

// Field checks reuse the scene reader: its "file" is the message type, its path the field.
ProtocolError bad_field(const UserError& e, const std::string& type) {
  std::string path = e.where().json_path;
  std::string field = path.size() > 1 ? path.substr(1) : "";
  if (auto slash = field.find('/'); slash != std::string::npos) field = field.substr(0, slash);
  return {ProtocolError::Kind::bad_field, e.what(), field, type};
}

glm::vec3 coordinate(const JsonReader& r) {
  glm::vec3 v = r.vec3();
  for (int i = 0; i < 3; ++i)
    if (std::abs(v[i]) > 1e7f) r[size_t(i)].fail("coordinate beyond +-1e7");
  return v;
}

HelloMessage parse_hello(const JsonReader& r) {
  r.expect_keys({"type", "version", "client", "encoding", "token"});
  HelloMessage m;
  m.version = int(r.at("version").integer_in(0, 1'000'000));
  if (auto c = r.find("client")) m.client = c->string().substr(0, 128);
  if (auto e = r.find("encoding")) m.encoding = encoding_from_string(e->one_of(encoding_names()));
  if (auto t = r.find("token")) m.token = t->string().substr(0, 512);
  return m;
}

CameraMessage parse_camera(const JsonReader& r) {
  r.expect_keys({"type", "seq", "time", "eye", "look_at", "up", "fov"});
  CameraMessage m;
  m.seq = uint32_t(r.at("seq").integer_in(1, UINT32_MAX));
  m.time = r.find("time") ? r.at("time").number() : 0.0;
  m.spec.eye = coordinate(r.at("eye"));
  m.spec.look_at = coordinate(r.at("look_at"));
  m.spec.up = coordinate(r.at("up"));
  m.spec.fov_degrees = float(r.at("fov").number_in(0, 180, true, true));
  if (auto problem = find_camera_problem(m.spec)) r.at(problem->field).fail(problem->problem);
  return m;
}

SettingsMessage parse_settings(const JsonReader& r) {
  r.expect_keys({"type", "alpha", "jitter", "shadows", "reproject", "encoding", "jpeg_quality", "geometry",
                 "lossy_while_moving", "width", "height", "isovalues"});
  SettingsMessage m;
  if (auto v = r.find("alpha")) m.alpha = float(v->number_in(0, 1, true, false));
  if (auto v = r.find("jitter")) m.jitter = v->boolean();
  if (auto v = r.find("reproject")) m.reproject = v->boolean();
  if (auto v = r.find("shadows")) m.shadows = v->boolean();
  if (auto v = r.find("encoding")) m.encoding = encoding_from_string(v->one_of(encoding_names()));
  if (auto v = r.find("jpeg_quality")) m.jpeg_quality = int(v->integer_in(1, 100));
  if (auto v = r.find("geometry")) m.geometry = v->boolean();
  if (auto v = r.find("lossy_while_moving")) m.lossy_while_moving = v->boolean();
  if (r.has("width") != r.has("height")) r.fail("width and height go together");
  if (auto v = r.find("width")) m.width = int(v->integer_in(kMinSize, kMaxWidth));
  if (auto v = r.find("height")) m.height = int(v->integer_in(kMinSize, kMaxHeight));
  if (auto v = r.find("isovalues")) {
    v->expect_array();
    if (v->size() > kMaxVolumes) v->fail(fmt::format("at most {} isovalues (a scene holds at most {} volumes)",
                                                     kMaxVolumes, kMaxVolumes));
    m.isovalues.emplace();
    for (size_t i = 0; i < v->size(); ++i) m.isovalues->push_back(float((*v)[i].number_in(-1e30, 1e30, false, false)));
  }
  return m;
}

AckMessage parse_ack(const JsonReader& r) {
  r.expect_keys({"type", "seq"});
  return {uint32_t(r.at("seq").integer_in(1, UINT32_MAX))};
}

SceneMessage parse_scene(const JsonReader& r) {
  r.expect_keys({"type", "name"});
  SceneMessage m{r.at("name").string()};
  if (!valid_client_name(m.name)) r.at("name").fail("a scene name is 1 to 64 of A-Za-z0-9_.-");
  return m;
}

StillMessage parse_still(const JsonReader& r) {
  r.expect_keys({"type", "samples"});
  return {int(r.at("samples").integer_in(1, kMaxStillSamplesPerPixel))};
}

}  // namespace

const char* to_string(ProtocolError::Kind kind) {
  switch (kind) {
    case ProtocolError::Kind::invalid_json: return "invalid_json";
    case ProtocolError::Kind::unknown_type: return "unknown_type";
    case ProtocolError::Kind::bad_field: return "bad_field";
  }
  return "?";
}

std::variant<ClientMessage, ProtocolError> parse_client_message(std::string_view text) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    return ProtocolError{ProtocolError::Kind::invalid_json, std::string("invalid JSON: ") + e.what(), "", ""};
  }
  if (!doc.is_object()) return ProtocolError{ProtocolError::Kind::invalid_json, "a message is a JSON object", "", ""};
  auto type_it = doc.find("type");
  if (type_it == doc.end() || !type_it->is_string())
    return ProtocolError{ProtocolError::Kind::unknown_type, "a message needs a string \"type\"", "type", ""};
  const std::string type = type_it->get<std::string>();
  JsonReader r(doc, type);
  try {
    if (type == "hello") return parse_hello(r);
    if (type == "camera") return parse_camera(r);
    if (type == "settings") return parse_settings(r);
    if (type == "ack") return parse_ack(r);
    if (type == "scene") return parse_scene(r);
    if (type == "still") return parse_still(r);
  } catch (const UserError& e) {
    return bad_field(e, type);
  }
  return ProtocolError{ProtocolError::Kind::unknown_type,
                       fmt::format("unknown message type \"{}\"", type.substr(0, 64)), "type", ""};
}

nlohmann::json error_message(const std::string& code, const std::string& message, const std::string& field,
                             const std::string& for_type) {
  nlohmann::json j = {{"type", "error"}, {"code", code}, {"message", message}};
  if (!field.empty()) j["field"] = field;
  if (!for_type.empty()) j["for"] = for_type;
  return j;
}

nlohmann::json camera_json(const CameraSpec& c, uint32_t seq) {
  return {{"type", "camera"}, {"seq", seq}, {"eye", {c.eye.x, c.eye.y, c.eye.z}},
          {"look_at", {c.look_at.x, c.look_at.y, c.look_at.z}}, {"up", {c.up.x, c.up.y, c.up.z}},
          {"fov", c.fov_degrees}};
}

nlohmann::json client_settings_json(const nlohmann::json& session_settings, const DeltaFormat& format) {
  nlohmann::json m = session_settings;
  m["encoding"] = to_string(format.encoding);
  m["jpeg_quality"] = format.jpeg_quality;
  m["geometry"] = format.geometry;
  m["lossy_while_moving"] = format.lossy_while_moving;
  return m;
}

std::vector<uint8_t> still_message(const std::string& metadata_json, const std::vector<uint8_t>& png) {
  std::vector<uint8_t> m(8 + metadata_json.size() + png.size());
  std::copy(kStillMagic, kStillMagic + 4, m.begin());
  const uint32_t length = uint32_t(metadata_json.size());
  for (size_t i = 0; i < 4; ++i) m[4 + i] = uint8_t(length >> (8 * i));
  std::copy(metadata_json.begin(), metadata_json.end(), m.begin() + 8);
  std::copy(png.begin(), png.end(), m.begin() + 8 + ptrdiff_t(metadata_json.size()));
  return m;
}

bool valid_session_name(std::string_view name) { return valid_client_name(name); }

}  // namespace frameless::net
