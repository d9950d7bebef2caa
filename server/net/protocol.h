#pragma once
// The JSON messages of proto/PROTOCOL.md: parsing and checking what clients send, and building
// what the server sends. No networking here, so every rule is unit-tested on its own.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "engine/view.h"
#include "net/delta.h"
#include "scene/camera.h"

namespace frameless::net {

inline constexpr int kProtocolVersion = 3;
inline constexpr size_t kMaxClientMessageBytes = 64 * 1024;
// The most deltas in flight to one client, whatever its link (the hello's max_unacked); within it
// the delivery policy keeps the bytes in flight near what the link holds (DeliveryPolicy).
inline constexpr uint32_t kMaxUnackedDeltas = 8;
inline constexpr int kMinSize = 16, kMaxWidth = 3840, kMaxHeight = 2160;
// A still may take at most this many primary samples (pixels x samples per pixel): about ten
// seconds of one core on the default scene.
inline constexpr int kMaxStillSamplesPerPixel = 256;
inline constexpr uint64_t kMaxStillSamples = uint64_t(1) << 25;

struct HelloMessage {
  int version = 0;
  std::string client;
  std::optional<Encoding> encoding;
  std::optional<std::string> token;  // when the server has one and the URL did not carry it
};
struct CameraMessage {
  uint32_t seq = 0;
  double time = 0.0;
  CameraSpec spec;
};
struct SettingsMessage {
  std::optional<float> alpha;
  std::optional<bool> jitter, shadows, reproject;
  std::optional<Encoding> encoding;
  std::optional<int> jpeg_quality;
  std::optional<bool> geometry;  // this client only
  std::optional<bool> lossy_while_moving;  // this client only
  std::optional<int> width, height;
  // One per volume of the session's scene (hello.scene.volumes); checked against the scene by
  // the session.
  std::optional<std::vector<float>> isovalues;
};
struct AckMessage {
  uint32_t seq = 0;
};
// Switch the session's scene to one the server serves, by name (never a path).
struct SceneMessage {
  std::string name;
};
// Render the session's current view as a still at this many samples per pixel.
struct StillMessage {
  int samples = 1;
};
using ClientMessage = std::variant<HelloMessage, CameraMessage, SettingsMessage, AckMessage, SceneMessage, StillMessage>;

// What is wrong with a client message, and what the server does about it.
struct ProtocolError {
  enum class Kind {
    invalid_json,  // close 1007
    unknown_type,  // error reply
    bad_field,     // error reply
  } kind = Kind::bad_field;
  std::string message;   // "camera: /fov: 200 is out of range: must be in (0, 180)"
  std::string field;     // "fov"
  std::string for_type;  // "camera"
};

std::variant<ClientMessage, ProtocolError> parse_client_message(std::string_view text);

const char* to_string(ProtocolError::Kind kind);
nlohmann::json error_message(const std::string& code, const std::string& message, const std::string& field = "",
                             const std::string& for_type = "");
nlohmann::json camera_json(const CameraSpec& spec, uint32_t seq);
// The settings message one client is sent: the session's settings and its own delta format
// (encoding, JPEG quality, geometry).
nlohmann::json client_settings_json(const nlohmann::json& session_settings, const DeltaFormat& format);

// The binary still message: magic "FLS2", the metadata's length (uint32 LE), the metadata (a
// JSON object of type "still"), then the PNG file to the end.
inline constexpr char kStillMagic[4] = {'F', 'L', 'S', '2'};
std::vector<uint8_t> still_message(const std::string& metadata_json, const std::vector<uint8_t>& png);

// Session and scene names: 1 to 64 of [A-Za-z0-9_.-].
bool valid_session_name(std::string_view name);

}  // namespace frameless::net
