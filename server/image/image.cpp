#include "image/image.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "util/check.h"
#include "util/user_error.h"

namespace frameless {

void write_image(const Image& image, const std::string& path) {
  FRAMELESS_CHECK(image.width > 0 && image.height > 0);
  auto out = OIIO::ImageOutput::create(path);
  if (!out) {
    OIIO::geterror();  // clear OIIO's pending message
    throw UserError({path, ""}, fmt::format("cannot write images of type \"{}\" (try .png, .jpg or .exr)",
                                            std::filesystem::path(path).extension().string()));
  }
  bool is_float = out->supports("float") == 0 ? false : true;
  std::string format_name = out->format_name();
  bool eight_bit = format_name == "png" || format_name == "jpeg" || format_name == "bmp" || format_name == "targa" ||
                   format_name == "gif" || !is_float;
  OIIO::ImageSpec spec(image.width, image.height, 3, eight_bit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  if (!out->open(path, spec)) {
    std::string why = out->geterror();
    throw UserError({path, ""}, fmt::format("cannot write: {}", why.empty() ? "open failed" : why));
  }
  bool ok;
  if (eight_bit) {
    std::vector<uint8_t> bytes(image.pixels.size() * 3);
    for (size_t i = 0; i < image.pixels.size(); ++i)
      for (int c = 0; c < 3; ++c)
        bytes[3 * i + size_t(c)] = uint8_t(std::lround(std::clamp(image.pixels[i][c], 0.0f, 1.0f) * 255.0f));
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  } else {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, image.pixels.data());
  }
  ok = out->close() && ok;
  if (!ok) throw UserError({path, ""}, fmt::format("cannot write: {}", out->geterror()));
}

Image read_image(const std::string& path) {
  auto in = OIIO::ImageInput::open(path);
  if (!in) throw UserError({path, ""}, fmt::format("cannot read image: {}", OIIO::geterror()));
  const OIIO::ImageSpec& spec = in->spec();
  std::vector<float> data(size_t(spec.width) * size_t(spec.height) * size_t(spec.nchannels));
  if (!in->read_image(0, 0, 0, spec.nchannels, OIIO::TypeDesc::FLOAT, data.data()))
    throw UserError({path, ""}, fmt::format("cannot read image: {}", in->geterror()));
  Image image(spec.width, spec.height);
  for (size_t i = 0; i < image.pixels.size(); ++i)
    for (int c = 0; c < 3; ++c)
      image.pixels[i][c] = data[i * size_t(spec.nchannels) + size_t(std::min(c, spec.nchannels - 1))];
  return image;
}

std::string ImageDifference::to_string() const {
  return fmt::format("mean {:.3f}/255, max {:.1f}/255, {:.3f}% of pixels over threshold", mean, max,
                     100.0 * fraction_over);
}

ImageDifference compare_images(const Image& a, const Image& b, double threshold_255) {
  FRAMELESS_CHECK(a.width == b.width && a.height == b.height);
  ImageDifference d;
  size_t over = 0;
  for (size_t i = 0; i < a.pixels.size(); ++i) {
    double worst = 0.0;
    for (int c = 0; c < 3; ++c) {
      double diff = std::abs(double(a.pixels[i][c]) - double(b.pixels[i][c])) * 255.0;
      d.mean += diff;
      worst = std::max(worst, diff);
    }
    d.max = std::max(d.max, worst);
    if (worst > threshold_255) ++over;
  }
  d.mean /= double(a.pixels.size() * 3);
  d.fraction_over = double(over) / double(a.pixels.size());
  return d;
}

}  // namespace frameless
