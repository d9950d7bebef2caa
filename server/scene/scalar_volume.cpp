#include "scene/scalar_volume.h"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <numbers>

#include "util/input_file.h"
#include "util/progress.h"

namespace frameless {

glm::vec2 ScalarVolume::range() const {
  if (values.empty()) return glm::vec2(0.0f);
  auto [lo, hi] = std::minmax_element(values.begin(), values.end());
  return {*lo, *hi};
}

glm::vec3 ScalarVolume::extent() const { return glm::vec3(size - 1) * spacing; }

size_t sample_bytes(SampleType type) {
  switch (type) {
    case SampleType::int8:
    case SampleType::uint8: return 1;
    case SampleType::int16:
    case SampleType::uint16: return 2;
    case SampleType::float32: return 4;
    case SampleType::float64: return 8;
  }
  return 1;
}

SampleType parse_sample_type(std::string_view name, const InputLocation& where) {
  if (name == "int8") return SampleType::int8;
  if (name == "uint8") return SampleType::uint8;
  if (name == "int16") return SampleType::int16;
  if (name == "uint16") return SampleType::uint16;
  if (name == "float32") return SampleType::float32;
  if (name == "float64") return SampleType::float64;
  throw UserError(where, fmt::format("unknown sample type \"{}\" (int8, uint8, int16, uint16, float32, float64)", name));
}

namespace {

template <typename T>
T load_sample(const unsigned char* p, bool swap) {
  unsigned char bytes[sizeof(T)];
  std::memcpy(bytes, p, sizeof(T));
  if (swap) std::reverse(bytes, bytes + sizeof(T));
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

float decode(const unsigned char* p, SampleType type, bool swap) {
  switch (type) {
    case SampleType::int8: return float(int8_t(*p));
    case SampleType::uint8: return float(*p);
    case SampleType::int16: return float(load_sample<int16_t>(p, swap));
    case SampleType::uint16: return float(load_sample<uint16_t>(p, swap));
    case SampleType::float32: return load_sample<float>(p, swap);
    case SampleType::float64: return float(load_sample<double>(p, swap));
  }
  return 0.0f;
}

void check_size(glm::ivec3 size, const InputLocation& where, const std::string& path) {
  for (int a = 0; a < 3; ++a)
    if (size[a] < 2 || size[a] > kMaxVolumeSide)
      throw UserError(where, fmt::format("volume \"{}\": {} samples along axis {} (each axis needs 2 to {})", path,
                                         size[a], a, kMaxVolumeSide));
}

// Reads the samples from `in` (after `prefix`, bytes already read from it) into a volume.
ScalarVolume read_samples(InputFile& in, std::string_view prefix, const RawVolumeLayout& layout,
                          const std::string& path, const InputLocation& where, SceneBudget* budget) {
  check_size(layout.size, where, path);
  ScalarVolume volume;
  volume.size = layout.size;
  const size_t count = volume.sample_count();
  const size_t width = sample_bytes(layout.type);
  // The file must hold exactly header + samples: a size mismatch is the usual sign of wrong
  // sizes or type in the scene, better said than rendered as noise.
  const size_t data_bytes = count * width;
  const size_t file_bytes = in.size();
  if (file_bytes != layout.header_bytes + data_bytes)
    throw UserError(where, fmt::format("volume \"{}\" holds {} bytes, but {} x {} x {} {}-byte samples after {} "
                                       "header bytes need {}",
                                       path, file_bytes, layout.size.x, layout.size.y, layout.size.z, width,
                                       layout.header_bytes, layout.header_bytes + data_bytes));
  if (budget) budget->charge(count, SceneBudget::kBytesPerVoxel, where, fmt::format("{} volume samples", count));
  volume.values.resize(count);
  const bool swap = layout.big_endian != (std::endian::native == std::endian::big) && width > 1;
  // The prefix may hold the header and the first samples.
  size_t skip = layout.header_bytes;
  std::string carry(prefix.substr(std::min(skip, prefix.size())));
  skip -= std::min(skip, prefix.size());
  std::vector<unsigned char> chunk;
  while (skip > 0) {  // header bytes past the prefix
    chunk.resize(std::min<size_t>(skip, size_t(1) << 20));
    in.read(chunk.data(), chunk.size());
    skip -= chunk.size();
  }
  progress::Task task("reading volume", count, "samples");
  size_t next = 0;
  constexpr size_t kChunkSamples = size_t(1) << 18;
  while (next < count) {
    const size_t n = std::min(kChunkSamples, count - next);
    chunk.resize(n * width);
    size_t have = std::min(carry.size(), chunk.size());
    std::memcpy(chunk.data(), carry.data(), have);
    carry.erase(0, have);
    if (have < chunk.size()) in.read(chunk.data() + have, chunk.size() - have);
    for (size_t i = 0; i < n; ++i) {
      float v = decode(chunk.data() + i * width, layout.type, swap);
      if (!std::isfinite(v))
        throw UserError(where, fmt::format("volume \"{}\": sample {} is not a finite number", path, next + i));
      volume.values[next + i] = v;
    }
    next += n;
    task.set(next);
  }
  return volume;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> words(std::string_view s) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
    size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

int64_t parse_integer(std::string_view s, const InputLocation& where, std::string_view field) {
  int64_t v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size())
    throw UserError(where, fmt::format("NRRD: {}: \"{}\" is not an integer", field, s));
  return v;
}

double parse_real(std::string_view s, const InputLocation& where, std::string_view field) {
  if (s == "nan" || s == "NaN" || s == "NAN") return NAN;
  double v = 0;
  auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || end != s.data() + s.size())
    throw UserError(where, fmt::format("NRRD: {}: \"{}\" is not a number", field, s));
  return v;
}

SampleType nrrd_type(std::string_view name, const InputLocation& where) {
  static const std::pair<std::string_view, SampleType> kNames[] = {
      {"signed char", SampleType::int8},     {"int8", SampleType::int8},
      {"int8_t", SampleType::int8},          {"uchar", SampleType::uint8},
      {"unsigned char", SampleType::uint8},  {"uint8", SampleType::uint8},
      {"uint8_t", SampleType::uint8},        {"short", SampleType::int16},
      {"short int", SampleType::int16},      {"signed short", SampleType::int16},
      {"signed short int", SampleType::int16}, {"int16", SampleType::int16},
      {"int16_t", SampleType::int16},        {"ushort", SampleType::uint16},
      {"unsigned short", SampleType::uint16}, {"unsigned short int", SampleType::uint16},
      {"uint16", SampleType::uint16},        {"uint16_t", SampleType::uint16},
      {"float", SampleType::float32},        {"double", SampleType::float64},
  };
  for (const auto& [n, t] : kNames)
    if (n == name) return t;
  throw UserError(where, fmt::format("NRRD: type \"{}\" is not supported (8- and 16-bit integers, float, double)",
                                     name.substr(0, 40)));
}

}  // namespace

NrrdHeader parse_nrrd_header(std::string_view text, const InputLocation& where) {
  if (text.size() < 8 || text.substr(0, 7) != "NRRD000" || text[7] < '1' || text[7] > '5')
    throw UserError(where, "not a NRRD file (no NRRD0001-NRRD0005 magic)");
  NrrdHeader h;
  bool have_type = false, have_sizes = false, have_dimension = false, have_encoding = false, have_endian = false;
  size_t pos = text.find('\n');
  if (pos == std::string_view::npos) throw UserError(where, "NRRD: the header has no end (a blank line)");
  ++pos;
  bool ended = false;
  while (pos < text.size()) {
    size_t eol = text.find('\n', pos);
    if (eol == std::string_view::npos) {
      // A detached header (.nhdr) may end with the file; the last line is still a line.
      eol = text.size();
    }
    std::string_view line = text.substr(pos, eol - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = eol + 1;
    if (line.empty()) {
      ended = true;
      break;
    }
    if (line.front() == '#') continue;
    if (line.find(":=") != std::string_view::npos) continue;  // key/value pairs: not ours
    size_t colon = line.find(": ");
    if (colon == std::string_view::npos)
      throw UserError(where, fmt::format("NRRD: \"{}\" is not a field (\"name: value\")", line.substr(0, 60)));
    std::string_view field = line.substr(0, colon), value = trim(line.substr(colon + 2));
    if (field == "type") {
      h.layout.type = nrrd_type(value, where);
      have_type = true;
    } else if (field == "dimension") {
      if (parse_integer(value, where, field) != 3)
        throw UserError(where, fmt::format("NRRD: dimension {} (a volume has 3)", value.substr(0, 20)));
      have_dimension = true;
    } else if (field == "sizes") {
      auto w = words(value);
      if (w.size() != 3) throw UserError(where, "NRRD: sizes: expected three sizes");
      for (int a = 0; a < 3; ++a) {
        int64_t s = parse_integer(w[size_t(a)], where, field);
        if (s < 2 || s > kMaxVolumeSide)
          throw UserError(where, fmt::format("NRRD: sizes: {} samples along axis {} (each axis needs 2 to {})", s, a,
                                             kMaxVolumeSide));
        h.layout.size[a] = int(s);
      }
      have_sizes = true;
    } else if (field == "encoding") {
      if (value != "raw")
        throw UserError(where, fmt::format("NRRD: encoding \"{}\" is not supported (raw only)", value.substr(0, 20)));
      have_encoding = true;
    } else if (field == "endian") {
      if (value != "little" && value != "big")
        throw UserError(where, fmt::format("NRRD: endian \"{}\" (little or big)", value.substr(0, 20)));
      h.layout.big_endian = value == "big";
      have_endian = true;
    } else if (field == "spacings") {
      auto w = words(value);
      if (w.size() != 3) throw UserError(where, "NRRD: spacings: expected three spacings");
      for (int a = 0; a < 3; ++a) {
        double s = parse_real(w[size_t(a)], where, field);
        if (std::isnan(s)) s = 1.0;
        if (!(s > 0.0 && s < 1e6)) throw UserError(where, fmt::format("NRRD: spacings: {} must be in (0, 1e6)", s));
        h.spacing[a] = float(s);
      }
    } else if (field == "byte skip") {
      int64_t skip = parse_integer(value, where, field);
      if (skip < 0 || skip > int64_t(kMaxVolumeFileBytes))
        throw UserError(where, fmt::format("NRRD: byte skip {} is not supported (0 or more)", skip));
      h.layout.header_bytes = size_t(skip);
    } else if (field == "line skip") {
      if (parse_integer(value, where, field) != 0) throw UserError(where, "NRRD: line skip is not supported");
    } else if (field == "data file" || field == "datafile") {
      // One file beside the header, by name: never a path elsewhere, nor a list of files.
      if (value.empty() || value.find_first_of("/\\ \t%") != std::string_view::npos || value == "." ||
          value == ".." || value == "LIST")
        throw UserError(where, fmt::format("NRRD: data file \"{}\" must be one file name in the header's folder",
                                           value.substr(0, 60)));
      h.data_file = std::string(value);
    }
    // Every other field (space, kinds, centers, content, ...) does not change the samples.
  }
  if (!have_type || !have_dimension || !have_sizes || !have_encoding)
    throw UserError(where, "NRRD: the header needs type, dimension, sizes and encoding");
  if (!have_endian && sample_bytes(h.layout.type) > 1) throw UserError(where, "NRRD: multi-byte samples need endian");
  if (!ended && h.data_file.empty()) throw UserError(where, "NRRD: the header has no end (a blank line)");
  h.header_end = std::min(pos, text.size());
  return h;
}

ScalarVolume read_raw_volume(const std::string& path, const RawVolumeLayout& layout, const InputLocation& where,
                             SceneBudget* budget) {
  InputFile in(path, kMaxVolumeFileBytes, where, "volume");
  return read_samples(in, {}, layout, path, where, budget);
}

ScalarVolume read_nrrd_volume(const std::string& path, const InputLocation& where, SceneBudget* budget) {
  InputFile in(path, kMaxVolumeFileBytes, where, "NRRD volume");
  constexpr size_t kMaxHeaderBytes = size_t(64) << 10;
  std::string prefix(std::min(in.size(), kMaxHeaderBytes), '\0');
  in.read(prefix.data(), prefix.size());
  const size_t end = prefix.find("\n\n") != std::string::npos   ? prefix.find("\n\n") + 2
                     : prefix.find("\r\n\r\n") != std::string::npos ? prefix.find("\r\n\r\n") + 4
                                                                   : prefix.size();
  NrrdHeader header = parse_nrrd_header(std::string_view(prefix).substr(0, end), where);
  ScalarVolume volume;
  if (header.data_file.empty()) {
    if (end == prefix.size() && prefix.size() == kMaxHeaderBytes)
      throw UserError(where, fmt::format("NRRD \"{}\": no header end in its first 64 KiB", path));
    RawVolumeLayout layout = header.layout;
    layout.header_bytes += end;
    volume = read_samples(in, prefix, layout, path, where, budget);
  } else {
    const std::string data = (std::filesystem::path(path).parent_path() / header.data_file).string();
    InputFile detached(data, kMaxVolumeFileBytes, where, "NRRD data file");
    volume = read_samples(detached, {}, header.layout, data, where, budget);
  }
  volume.spacing = header.spacing;
  return volume;
}

float volume_signal(const VolumeRecipe& recipe, glm::vec3 p) {
  switch (recipe.shape) {
    case VolumeShape::marschner_lobb: {
      constexpr float pi = std::numbers::pi_v<float>;
      const float r = std::sqrt(p.x * p.x + p.y * p.y);
      const float rho_r = std::cos(2.0f * pi * recipe.frequency * std::cos(pi * r / 2.0f));
      return (1.0f - std::sin(pi * p.z / 2.0f) + recipe.alpha * (1.0f + rho_r)) / (2.0f * (1.0f + recipe.alpha));
    }
    case VolumeShape::sphere_distance: return std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z);
  }
  return 0.0f;
}

ScalarVolume generate_volume(const VolumeRecipe& recipe) {
  ScalarVolume volume;
  const int n = recipe.samples;
  volume.size = glm::ivec3(n);
  volume.values.resize(volume.sample_count());
  const float step = 2.0f / float(n - 1);
  size_t i = 0;
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        volume.values[i++] = volume_signal(recipe, glm::vec3(-1.0f) + step * glm::vec3(float(x), float(y), float(z)));
  return volume;
}

}  // namespace frameless
