#include "formats/ply_header.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <sstream>
#include <vector>

namespace frameless {
namespace {

constexpr size_t kMaxHeaderBytes = 64 * 1024;

bool is_type(const std::string& t) {
  static const char* kTypes[] = {"char",  "uchar", "short", "ushort",  "int",    "uint",   "float",  "double", "int8",
                                 "uint8", "int16", "uint16", "int32", "uint32", "float32", "float64"};
  return std::find(std::begin(kTypes), std::end(kTypes), t) != std::end(kTypes);
}

bool is_name(const std::string& s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

bool is_count(const std::string& s) {
  return !s.empty() && s.size() <= 12 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

std::string find_ply_header_problem(std::string_view file) {
  size_t end = file.find("end_header");
  if (end == std::string_view::npos || end > kMaxHeaderBytes) return "the PLY header has no end_header";
  if (end + 10 < file.size() && file[end + 10] != '\n' && file[end + 10] != '\r')
    return "the PLY header's end_header line has more on it";
  std::istringstream lines{std::string(file.substr(0, end + 10))};
  std::string line;
  int number = 0;
  bool element = false;
  while (std::getline(lines, line)) {
    ++number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string s; words >> s;) w.push_back(s);
    auto bad = [&](const char* what) { return fmt::format("PLY header line {}: {}", number, what); };
    if (number == 1) {
      if (line != "ply") return bad("expected \"ply\"");
      continue;
    }
    if (number == 2) {
      if (w.size() != 3 || w[0] != "format" ||
          (w[1] != "ascii" && w[1] != "binary_little_endian" && w[1] != "binary_big_endian") || w[2] != "1.0")
        return bad("expected \"format ascii|binary_little_endian|binary_big_endian 1.0\"");
      continue;
    }
    if (w.empty()) return bad("an empty line");
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") return w.size() == 1 ? "" : bad("text after end_header");
    if (w[0] == "element") {
      if (w.size() != 3 || !is_name(w[1]) || !is_count(w[2])) return bad("expected \"element NAME COUNT\"");
      element = true;
      continue;
    }
    if (w[0] == "property") {
      if (!element) return bad("a property before any element");
      if (w.size() == 3 && is_type(w[1]) && is_name(w[2])) continue;
      if (w.size() == 5 && w[1] == "list" && is_type(w[2]) && is_type(w[3]) && is_name(w[4])) continue;
      return bad("expected \"property TYPE NAME\" or \"property list TYPE TYPE NAME\"");
    }
    return bad("not a PLY header line");
  }
  return "the PLY header has no end_header line";
}

}  // namespace frameless
