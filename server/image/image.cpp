// The image facts that need no codec: formats by extension, the AOV list, differences. Built
// into the core and into the codec module (image_codec.h), which asks the same questions.
#include "image/image.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "util/check.h"
#include "util/user_error.h"

namespace frameless {
namespace {

std::string extension_of(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

}  // namespace

bool is_float_format(const std::string& path) {
  const std::string e = extension_of(path);
  return e == ".exr" || e == ".tif" || e == ".tiff" || e == ".hdr";
}

bool holds_aovs(const std::string& path) { return extension_of(path) == ".exr"; }

std::vector<Aov> parse_aovs(const std::string& list) {
  if (list == "all") return {Aov::depth, Aov::normal, Aov::object};
  std::vector<Aov> aovs;
  if (list == "none" || list.empty()) return aovs;
  size_t start = 0;
  while (start <= list.size()) {
    const size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    Aov aov;
    if (name == "depth") aov = Aov::depth;
    else if (name == "normal") aov = Aov::normal;
    else if (name == "object") aov = Aov::object;
    else
      throw UserError(fmt::format("--aov: \"{}\" is not a channel: depth, normal, object (comma-separated), all or none",
                                  name));
    if (std::find(aovs.begin(), aovs.end(), aov) == aovs.end()) aovs.push_back(aov);
    start = comma + 1;
  }
  return aovs;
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
