// Opens the codec module (image_codec.h) on the first image read or written; the image API's
// file functions (image.h) go through it.
#include <dlfcn.h>
#include <fmt/format.h>

#include <mutex>
#include <system_error>

#include "image/image_codec.h"
#include "util/user_error.h"

namespace frameless {

const ImageCodec* open_image_codec(const std::filesystem::path& module, std::string& why) {
  // RTLD_LOCAL keeps OpenImageIO's libraries out of the global scope; RTLD_LAZY binds their
  // functions when first called rather than all of them here.
  void* handle = dlopen(module.c_str(), RTLD_LAZY | RTLD_LOCAL);
  if (!handle) {
    const char* e = dlerror();
    why = e ? e : fmt::format("{}: cannot be opened", module.string());
    return nullptr;
  }
  auto entry = reinterpret_cast<const ImageCodec* (*)()>(dlsym(handle, kImageCodecEntryPoint));
  const ImageCodec* codec = entry ? entry() : nullptr;
  if (!codec || codec->version != kImageCodecVersion) {
    why = codec ? fmt::format("{}: version {}, this build needs {}", module.string(), codec->version, kImageCodecVersion)
                : fmt::format("{}: not an image codec (no {})", module.string(), kImageCodecEntryPoint);
    dlclose(handle);
    return nullptr;
  }
  return codec;  // never closed: another thread may be in it until the process ends
}

namespace {

std::vector<std::filesystem::path> codec_places() {
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
  if (ec) return {};
  return {dir / kImageCodecFileName, dir.parent_path() / "lib" / "frameless" / kImageCodecFileName};
}

}  // namespace

const ImageCodec& image_codec() {
  static std::once_flag once;
  static const ImageCodec* codec = nullptr;
  static std::string problem;
  std::call_once(once, [] {
    std::vector<std::filesystem::path> places = codec_places();
    for (const std::filesystem::path& place : places) {
      std::error_code ec;
      if (!std::filesystem::exists(place, ec)) continue;
      // The first one there is the answer, usable or not: a broken module is no reason to take
      // another build's.
      codec = open_image_codec(place, problem);
      return;
    }
    if (places.empty()) problem = "this executable's folder is unknown (/proc/self/exe)";
    else problem = fmt::format("{} is not installed (looked in {} and {})", kImageCodecFileName,
                               places[0].parent_path().string(), places[1].parent_path().string());
  });
  if (!codec) throw UserError(fmt::format("images cannot be read or written: {}", problem));
  return *codec;
}

std::vector<uint8_t> encode_png(const Image& image) { return image_codec().encode_png(image); }

void write_image(const Image& image, const std::string& path, const PixelChannels* channels,
                 const std::vector<Aov>& aovs) {
  image_codec().write_image(image, path, channels, aovs);
}

Image read_image(const std::string& path, const std::function<void(int width, int height)>& before_decoding) {
  return image_codec().read_image(path, before_decoding);
}

Image read_image_bytes(const std::string& bytes, const std::string& name,
                       const std::function<void(int width, int height)>& before_decoding) {
  return image_codec().read_image_memory(bytes, name, before_decoding);
}

bool can_write_image(const std::string& path) { return image_codec().can_write(path); }

}  // namespace frameless
