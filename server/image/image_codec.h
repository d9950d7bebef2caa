#pragma once
// The image files' encoder and decoder, a module of its own (libframeless_image_codec.so) that
// the core opens on the first image it reads or writes. Debian's OpenImageIO brings 260 shared
// libraries (OpenCV, GDAL, FFmpeg, ...): linked into the binary, the dynamic loader spent about
// 0.2 s resolving their symbols at every start of every command, server and test, whether or not
// it touched an image. The module is built with the binary and installed beside it; it throws
// UserError as the core does (one toolchain, one libstdc++), and its version must be this one.

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "image/image.h"

namespace frameless {

struct ImageCodec {
  int version = 0;  // kImageCodecVersion; a module from another build is refused, not called
  std::vector<uint8_t> (*encode_png)(const Image& image);
  void (*write_image)(const Image& image, const std::string& path, const PixelChannels* channels,
                      const std::vector<Aov>& aovs);
  Image (*read_image)(const std::string& path, const std::function<void(int width, int height)>& before_decoding);
  // The same from an encoded file's bytes in memory; `name`'s extension picks the format.
  Image (*read_image_memory)(const std::string& bytes, const std::string& name,
                             const std::function<void(int width, int height)>& before_decoding);
  bool (*can_write)(const std::string& path);  // whether the extension names a format it writes
};

// Bump when ImageCodec or the types it passes change.
inline constexpr int kImageCodecVersion = 2;
inline constexpr const char* kImageCodecEntryPoint = "frameless_image_codec";
inline constexpr const char* kImageCodecFileName = "libframeless_image_codec.so";

// The codec, opened once on first use from beside this executable (or from ../lib/frameless/,
// where a package puts it). Throws UserError when it is missing or from another build: then no
// image can be read or written, but everything else goes on.
const ImageCodec& image_codec();

// Opens the module at this path; nullptr and the reason when it cannot (tests and image_codec()).
const ImageCodec* open_image_codec(const std::filesystem::path& module, std::string& why);

}  // namespace frameless
