#pragma once
// A strict check of a PLY file's header before Assimp reads it. Assimp's PLY reader loops
// forever on some malformed headers (a fuzzer finds one in seconds), so only headers of the
// documented grammar go to it: "ply", one "format" line, then "comment", "obj_info",
// "element NAME COUNT" and "property TYPE NAME" / "property list TYPE TYPE NAME" lines, and
// "end_header".

#include <string>
#include <string_view>

namespace frameless {

// Empty when the header is well formed, else what is wrong and on which line.
std::string find_ply_header_problem(std::string_view file);

}  // namespace frameless
