#pragma once
// "Did you mean": the nearest of some known words to a mistyped one, for the scene loader's
// unknown keys and the command line's unknown commands and options.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace frameless {

// Levenshtein distance: insertions, deletions and substitutions of one character.
size_t edit_distance(std::string_view a, std::string_view b);

// The candidate nearest to `word` if it is at most `max_distance` away, else "".
std::string nearest_word(std::string_view word, const std::vector<std::string>& candidates, size_t max_distance);

}  // namespace frameless
