// The codec module (image_codec.h): every image file read or written, through OpenImageIO.
// Only the entry point is visible outside the module (-fvisibility=hidden).
#include "image/image_codec.h"

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "util/check.h"
#include "util/stderr_capture.h"
#include "util/user_error.h"

namespace frameless {
namespace {

// What 8-bit files hold: each channel clamped to [0, 1] and rounded to the nearest of 255 steps.
std::vector<uint8_t> to_rgb8(const Image& image) {
  std::vector<uint8_t> bytes(image.pixels.size() * 3);
  for (size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      bytes[3 * i + size_t(c)] = uint8_t(std::lround(std::clamp(image.pixels[i][c], 0.0f, 1.0f) * 255.0f));
  return bytes;
}

std::vector<uint8_t> png_in_memory(const Image& image) {
  FRAMELESS_CHECK(image.width > 0 && image.height > 0);
  std::vector<unsigned char> file;
  OIIO::Filesystem::IOVecOutput proxy(file);
  auto out = OIIO::ImageOutput::create("still.png");
  FRAMELESS_CHECK(out && out->supports("ioproxy"));
  OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::UINT8);
  OIIO::Filesystem::IOProxy* proxy_pointer = &proxy;
  spec.attribute("oiio:ioproxy", OIIO::TypeDesc::PTR, &proxy_pointer);
  std::vector<uint8_t> bytes = to_rgb8(image);
  bool ok = out->open("still.png", spec) && out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  ok = out->close() && ok;
  FRAMELESS_CHECK(ok);  // into memory: nothing outside this process can make it fail
  return {file.begin(), file.end()};
}

void write_image_file(const Image& image, const std::string& path, const PixelChannels* channels,
                      const std::vector<Aov>& aovs) {
  FRAMELESS_CHECK(image.width > 0 && image.height > 0);
  FRAMELESS_CHECK(aovs.empty() || (channels && holds_aovs(path)));
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    OIIO::geterror();  // clear OIIO's pending message
    throw UserError({path, ""}, fmt::format("cannot write images of type \"{}\" (try .png, .jpg or .exr)",
                                            std::filesystem::path(path).extension().string()));
  }
  const bool is_float = is_float_format(path);
  const size_t n = image.pixels.size();
  // The channels in file order, each pixel's values contiguous: float, but the object id uint32.
  std::vector<std::string> names = {"R", "G", "B"};
  std::vector<OIIO::TypeDesc> formats(3, is_float ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::UINT8);
  for (Aov a : aovs) {
    if (a == Aov::depth) names.push_back("Z"), formats.push_back(OIIO::TypeDesc::FLOAT);
    if (a == Aov::normal)
      for (const char* c : {"N.X", "N.Y", "N.Z"}) names.push_back(c), formats.push_back(OIIO::TypeDesc::FLOAT);
    if (a == Aov::object) names.push_back("id"), formats.push_back(OIIO::TypeDesc::UINT32);
  }
  OIIO::ImageSpec spec(image.width, image.height, int(names.size()), formats[0]);
  spec.channelnames = names;
  if (!aovs.empty()) spec.channelformats = formats;
  if (!out->open(path, spec)) {
    std::string why = out->geterror();
    throw UserError({path, ""}, fmt::format("cannot write: {}", why.empty() ? "open failed" : why));
  }
  bool ok;
  if (!is_float) {
    std::vector<uint8_t> bytes = to_rgb8(image);
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  } else if (aovs.empty()) {
    const Image& rgb = channels ? channels->radiance : image;
    ok = out->write_image(OIIO::TypeDesc::FLOAT, rgb.pixels.data());
  } else {
    // Mixed formats go in as their native types, one pixel after another (4 bytes a value).
    std::vector<uint32_t> native(n * names.size());
    size_t o = 0;
    auto put_float = [&](float v) { std::memcpy(&native[o++], &v, 4); };
    for (size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) put_float(channels->radiance.pixels[i][c]);
      for (Aov a : aovs) {
        if (a == Aov::depth) put_float(channels->depth[i]);
        if (a == Aov::normal)
          for (int c = 0; c < 3; ++c) put_float(channels->normal[i][c]);
        if (a == Aov::object) native[o++] = channels->object[i];
      }
    }
    ok = out->write_image(OIIO::TypeDesc::UNKNOWN, native.data());
  }
  ok = out->close() && ok;
  if (!ok) throw UserError({path, ""}, fmt::format("cannot write: {}", out->geterror()));
}

// Library messages may span lines; ours are one.
std::string one_line(std::string text) {
  for (char& c : text)
    if (c == '\n' || c == '\r') c = ' ';
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

// From a file, or from memory through `proxy` (then `path` only names it and its format).
Image read_image_from(const std::string& path, OIIO::Filesystem::IOProxy* proxy,
                      const std::function<void(int width, int height)>& before_decoding) {
  StderrCapture library_chatter;  // libpng and friends print their own errors
  auto in = OIIO::ImageInput::open(path, nullptr, proxy);
  if (!in) {
    library_chatter.release();
    throw UserError({path, ""}, fmt::format("cannot read image: {}", one_line(OIIO::geterror())));
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.width > kMaxImageSide || spec.height > kMaxImageSide ||
      spec.nchannels <= 0 || spec.nchannels > 64)
    throw UserError({path, ""}, fmt::format("cannot read image: {}x{} with {} channels is beyond {} a side", spec.width,
                                            spec.height, spec.nchannels, kMaxImageSide));
  if (before_decoding) before_decoding(spec.width, spec.height);
  std::vector<float> data(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data())) {
    library_chatter.release();
    throw UserError({path, ""}, fmt::format("cannot read image: {}", one_line(in->geterror())));
  }
  Image image(spec.width, spec.height);
  for (size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      image.pixels[i][c] = data[i * size_t(spec.nchannels) + size_t(std::min(c, spec.nchannels - 1))];
  return image;
}

Image read_image_file(const std::string& path, const std::function<void(int width, int height)>& before_decoding) {
  return read_image_from(path, nullptr, before_decoding);
}

Image read_image_memory(const std::string& bytes, const std::string& name,
                        const std::function<void(int width, int height)>& before_decoding) {
  OIIO::Filesystem::IOMemReader proxy(bytes.data(), bytes.size());
  return read_image_from(name, &proxy, before_decoding);
}

bool can_write(const std::string& path) {
  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
  if (!out) OIIO::geterror();  // clear OIIO's pending message
  return bool(out);
}

const ImageCodec kCodec{
    .version = kImageCodecVersion,
    .encode_png = png_in_memory,
    .write_image = write_image_file,
    .read_image = read_image_file,
    .read_image_memory = read_image_memory,
    .can_write = can_write,
};

}  // namespace
}  // namespace frameless

extern "C" __attribute__((visibility("default"))) const frameless::ImageCodec* frameless_image_codec() {
  return &frameless::kCodec;
}
