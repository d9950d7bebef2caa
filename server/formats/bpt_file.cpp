#include "formats/bpt_file.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <sstream>

#include "util/input_file.h"
#include "util/user_error.h"

namespace frameless {

std::vector<BezierPatch> read_bpt_file(const std::string& path, const std::string& scene_file,
                                       const std::string& json_path) {
  const InputLocation where{scene_file, json_path};
  std::istringstream in(read_input_file(path, kMaxPatchFileBytes, where, "patch file"));
  int line_number = 0;
  std::string line;
  // The next non-empty line, split into numbers.
  auto numbers = [&](size_t want, const char* what) {
    while (std::getline(in, line)) {
      ++line_number;
      if (line.find_first_not_of(" \t\r") != std::string::npos) break;
      line.clear();
    }
    std::istringstream fields(line);
    std::vector<double> out;
    for (double x; fields >> x;) out.push_back(x);
    if (out.size() != want || !fields.eof() || !std::all_of(out.begin(), out.end(), [](double x) { return std::isfinite(x); }))
      throw UserError(where, fmt::format("\"{}\" line {}: expected {} ({} numbers)", path, line_number, what, want));
    return out;
  };
  double count = numbers(1, "the patch count")[0];
  if (!(count >= 1 && count <= 1e6 && count == std::floor(count)))
    throw UserError(where, fmt::format("\"{}\" line {}: the patch count must be 1 to 1000000", path, line_number));
  std::vector<BezierPatch> patches(static_cast<size_t>(count));
  for (BezierPatch& patch : patches) {
    std::vector<double> degrees = numbers(2, "the degrees \"du dv\"");
    if (degrees[0] < 1 || degrees[0] > 15 || degrees[1] < 1 || degrees[1] > 15 || degrees[0] != std::floor(degrees[0]) ||
        degrees[1] != std::floor(degrees[1]))
      throw UserError(where, fmt::format("\"{}\" line {}: degrees must be integers from 1 to 15", path, line_number));
    patch.degree_u = int(degrees[0]);
    patch.degree_v = int(degrees[1]);
    for (int k = 0; k < patch.columns() * patch.rows(); ++k) {
      std::vector<double> p = numbers(3, "a control point \"x y z\"");
      patch.points.emplace_back(float(p[0]), float(p[1]), float(p[2]), 1.0f);
    }
  }
  return patches;
}

}  // namespace frameless
