#include "scene/scene_catalog.h"

#include <fmt/format.h>

#include "util/client_name.h"
#include "util/spelling.h"
#include "util/user_error.h"

namespace frameless {

void SceneCatalog::add(std::string name, std::string source, std::shared_ptr<const Scene> scene) {
  if (!valid_client_name(name))
    throw UserError({source, ""}, fmt::format("\"{}\" cannot be a scene's name: clients name scenes by 1 to 64 of "
                                              "A-Za-z0-9_.- (the file's name less .json); rename the file",
                                              name));
  if (const Entry* taken = find(name))
    throw UserError({source, ""}, fmt::format("two scenes would be named \"{}\": this file and {}; rename one", name,
                                              taken->source));
  entries_.push_back({std::move(name), std::move(source), std::move(scene)});
}

const SceneCatalog::Entry* SceneCatalog::find(std::string_view name) const {
  for (const Entry& e : entries_)
    if (e.name == name) return &e;
  return nullptr;
}

std::vector<std::string> SceneCatalog::names() const {
  std::vector<std::string> names;
  for (const Entry& e : entries_) names.push_back(e.name);
  return names;
}

std::string SceneCatalog::unknown_name_problem(std::string_view name) const {
  std::vector<std::string> all = names();
  std::string problem = fmt::format("no scene named \"{}\" is served here (the server serves: {})", name,
                                    fmt::join(all, ", "));
  if (std::string near = nearest_word(name, all, 2); !near.empty())
    problem += fmt::format("; did you mean \"{}\"?", near);
  return problem;
}

}  // namespace frameless
