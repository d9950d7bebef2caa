#pragma once
// An RGB float image and its files. Files go through OpenImageIO, the format following the
// extension (PNG, JPEG, EXR, TIFF, ...): 8-bit formats get the clamped, rounded values, float
// formats the linear ones, EXR with the per-pixel channels (AOVs) asked for. The file functions
// run in the codec module (image_codec.h), opened on first use; when it is missing they throw
// UserError.

#include <glm/vec3.hpp>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace frameless {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<glm::vec3> pixels;  // row-major, top row first

  Image() = default;
  Image(int w, int h) : width(w), height(h), pixels(size_t(w) * size_t(h), glm::vec3(0.0f)) {}
  glm::vec3& at(int x, int y) { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
  const glm::vec3& at(int x, int y) const { return pixels[size_t(y) * size_t(width) + size_t(x)]; }
};

// What a visualization user keeps beside the picture, per pixel (as OSPRay Studio's framebuffer
// channels), row-major like Image::pixels.
struct PixelChannels {
  Image radiance;                 // linear, unclamped
  std::vector<float> depth;       // distance along the primary ray; +inf for the background
  std::vector<glm::vec3> normal;  // world-space shading normal facing the eye; 0 for the background
  std::vector<uint32_t> object;   // the object's index in the scene; UINT32_MAX for the background
};

// The channels `--aov` picks. In an EXR file: depth is Z, the normal N.X N.Y N.Z, the object
// id (uint32); R G B are always there.
enum class Aov { depth, normal, object };
std::vector<Aov> parse_aovs(const std::string& list);  // "depth,normal" (or "all", "none"); UserError else

// Throws UserError naming the path when the extension is unknown or the file cannot be written.
// 8-bit formats (PNG, JPEG, ...) get the clamped, rounded picture; float formats (EXR, TIFF,
// HDR) the channels' linear radiance when given, else the picture, as float; EXR also holds
// the AOVs asked for (which need the channels).
void write_image(const Image& image, const std::string& path, const PixelChannels* channels = nullptr,
                 const std::vector<Aov>& aovs = {});
// Whether the extension names a format that images can be written in.
bool can_write_image(const std::string& path);
// Whether the file this path names holds float values (and, for EXR, AOVs).
bool is_float_format(const std::string& path);
bool holds_aovs(const std::string& path);
// The bytes of a PNG file of the image, 8 bits a channel as write_image makes them.
std::vector<uint8_t> encode_png(const Image& image);
// Throws UserError naming the path when the file cannot be read.
// Reads any format OpenImageIO knows as linear RGB. before_decoding, when given, sees the size
// from the header before any pixel is allocated (and may throw to refuse it); sizes beyond
// kMaxImageSide on a side are refused in any case.
inline constexpr int kMaxImageSide = 16384;
Image read_image(const std::string& path, const std::function<void(int width, int height)>& before_decoding = {});
// The same from an image file's bytes (a texture embedded in a GLB); `name` says where it came
// from in messages, and its extension (".png", ".jpg") the format.
Image read_image_bytes(const std::string& bytes, const std::string& name,
                       const std::function<void(int width, int height)>& before_decoding = {});

// Per-channel differences on the 0..255 scale, for regression tests and their messages.
struct ImageDifference {
  double mean = 0.0;            // mean absolute difference over all channels
  double max = 0.0;             // largest absolute difference
  double fraction_over = 0.0;   // fraction of pixels with some channel differing by more than the threshold
  std::string to_string() const;
};
ImageDifference compare_images(const Image& a, const Image& b, double threshold_255);

}  // namespace frameless
