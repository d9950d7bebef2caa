#pragma once
// Bezier patch files (.bpt): the patch count, then per patch "du dv" and (du + 1)(dv + 1)
// lines of "x y z", u varying fastest. The Newell teaset comes in this form.

#include <string>
#include <vector>

#include "scene/bezier_patch.h"

namespace frameless {

// Throws UserError (at `json_path` of `scene_file`) naming the line when the file cannot be
// read or does not follow the format.
std::vector<BezierPatch> read_bpt_file(const std::string& path, const std::string& scene_file,
                                       const std::string& json_path);

}  // namespace frameless
