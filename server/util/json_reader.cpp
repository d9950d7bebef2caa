#include "util/json_reader.h"

#include "util/input_file.h"
#include "util/spelling.h"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <fstream>
#include <sstream>
#include <vector>

namespace frameless {
namespace {

std::string escape_pointer_token(std::string_view key) {
  std::string out;
  for (char c : key) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

// Follows the parser through the document so that a syntax error can say which value it was in.
// Used only after a parse has failed, so it does not build anything.
class PathTracker final : public nlohmann::json_sax<nlohmann::json> {
 public:
  std::string path() const {
    std::string out;
    for (const Frame& f : stack_) {
      if (f.is_array) out += "/" + std::to_string(f.index);
      else if (f.has_key) out += "/" + escape_pointer_token(f.key);
    }
    return out.empty() ? "/" : out;
  }

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override {
    stack_.push_back({});
    return true;
  }
  bool key(string_t& k) override {
    stack_.back().key = k;
    stack_.back().has_key = true;
    return true;
  }
  bool end_object() override {
    stack_.pop_back();
    return value();
  }
  bool start_array(std::size_t) override {
    stack_.push_back({.is_array = true});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return value();
  }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception&) override {
    error_position = position;
    return false;
  }

  size_t error_position = 0;

 private:
  struct Frame {
    bool is_array = false;
    size_t index = 0;
    bool has_key = false;
    std::string key;
  };
  // A value finished: in an array the next one gets the next index; in an object the key is
  // spent until the next one arrives.
  bool value() {
    if (stack_.empty()) return true;
    if (stack_.back().is_array) ++stack_.back().index;
    else stack_.back().has_key = false;
    return true;
  }
  std::vector<Frame> stack_;
};

std::string line_column(std::string_view text, size_t byte) {
  size_t line = 1, column = 1;
  for (size_t i = 0; i < byte && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++line;
      column = 1;
    } else {
      ++column;
    }
  }
  return fmt::format("{}:{}", line, column);
}


}  // namespace

nlohmann::json parse_json_text(std::string_view text, const std::string& name) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // Syntax errors and numbers too large for a double; the tracker finds where either is.
    PathTracker tracker;
    nlohmann::json::sax_parse(text, &tracker);
    // nlohmann's messages start with "[json.exception.KIND.N] " and, for syntax errors, a
    // position we give in our own form: keep what says what was wrong.
    std::string what = e.what();
    if (what.starts_with("[json.exception.")) what = what.substr(what.find("] ") + 2);
    if (what.starts_with("parse error")) {
      if (auto colon = what.find(": "); colon != std::string::npos) what = what.substr(colon + 2);
    }
    if (what.find("invalid literal") != std::string::npos &&
        (text.find("NaN") != std::string_view::npos || text.find("Infinity") != std::string_view::npos))
      what += " (NaN and Infinity are not numbers in JSON)";
    size_t at = tracker.error_position == 0 ? 0 : tracker.error_position - 1;
    throw UserError({name + ":" + line_column(text, at), tracker.path()},
                    "invalid JSON: " + what);
  }
}

nlohmann::json parse_json_file(const std::string& path) {
  return parse_json_text(read_input_file(path, kMaxSceneFileBytes, {path, ""}, "JSON file"), path);
}

void JsonReader::fail(const std::string& problem) const { throw UserError(location(), problem); }

const char* JsonReader::type_name() const { return value_->type_name(); }

std::string JsonReader::child_path(std::string_view key) const {
  return path_ + "/" + escape_pointer_token(key);
}

void JsonReader::expect_object() const {
  if (!value_->is_object()) fail(fmt::format("expected an object, found {}", type_name()));
}

void JsonReader::expect_keys(std::initializer_list<std::string_view> allowed) const {
  expect_object();
  for (const auto& [key, unused] : value_->items()) {
    bool known = false;
    std::string_view nearest;
    size_t nearest_distance = SIZE_MAX;
    for (std::string_view a : allowed) {
      if (a == key) known = true;
      size_t d = edit_distance(key, a);
      if (d < nearest_distance) nearest_distance = d, nearest = a;
    }
    if (known) continue;
    std::string hint;
    if (nearest_distance <= 2) {
      hint = fmt::format(" (did you mean \"{}\"?)", nearest);
    } else {
      std::string all;
      for (std::string_view a : allowed) all += (all.empty() ? "" : ", ") + std::string(a);
      hint = " (allowed: " + all + ")";
    }
    throw UserError({file_, child_path(key)}, "unknown key" + hint);
  }
}

bool JsonReader::has(std::string_view key) const {
  return value_->is_object() && value_->contains(key);
}

JsonReader JsonReader::at(std::string_view key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end()) throw UserError({file_, child_path(key)}, "missing required key");
  return JsonReader(*it, file_, child_path(key));
}

std::optional<JsonReader> JsonReader::find(std::string_view key) const {
  expect_object();
  auto it = value_->find(key);
  if (it == value_->end()) return std::nullopt;
  return JsonReader(*it, file_, child_path(key));
}

void JsonReader::expect_array() const {
  if (!value_->is_array()) fail(fmt::format("expected an array, found {}", type_name()));
}

size_t JsonReader::size() const {
  expect_array();
  return value_->size();
}

JsonReader JsonReader::operator[](size_t index) const {
  expect_array();
  return JsonReader((*value_)[index], file_, path_ + "/" + std::to_string(index));
}

double JsonReader::number() const {
  if (!value_->is_number()) fail(fmt::format("expected a number, found {}", type_name()));
  double v = value_->get<double>();
  if (!std::isfinite(v)) fail("the number is not finite");
  return v;
}

double JsonReader::number_in(double low, double high, bool low_open, bool high_open) const {
  double v = number();
  bool below = low_open ? !(v > low) : !(v >= low);
  bool above = high_open ? !(v < high) : !(v <= high);
  if (below || above) {
    std::string range;
    if (high == HUGE_VAL) range = fmt::format("{} {}", low_open ? ">" : ">=", low);
    else range = fmt::format("in {}{}, {}{}", low_open ? "(" : "[", low, high, high_open ? ")" : "]");
    fail(fmt::format("{} is out of range: must be {}", v, range));
  }
  return v;
}

int64_t JsonReader::integer() const {
  if (!value_->is_number_integer()) fail(fmt::format("expected an integer, found {}", type_name()));
  if (value_->is_number_unsigned() && value_->get<uint64_t>() > uint64_t(INT64_MAX))
    fail("the integer is too large");
  return value_->get<int64_t>();
}

int64_t JsonReader::integer_in(int64_t low, int64_t high) const {
  int64_t v = integer();
  if (v < low || v > high) fail(fmt::format("{} is out of range: must be in [{}, {}]", v, low, high));
  return v;
}

bool JsonReader::boolean() const {
  if (!value_->is_boolean()) fail(fmt::format("expected true or false, found {}", type_name()));
  return value_->get<bool>();
}

std::string JsonReader::string() const {
  if (!value_->is_string()) fail(fmt::format("expected a string, found {}", type_name()));
  return value_->get<std::string>();
}

std::string JsonReader::one_of(std::initializer_list<std::string_view> choices) const {
  return one_of(std::vector<std::string>(choices.begin(), choices.end()));
}

std::string JsonReader::one_of(const std::vector<std::string>& choices) const {
  std::string s = string();
  std::string all;
  for (const std::string& c : choices) {
    if (c == s) return s;
    all += (all.empty() ? "" : ", ") + c;
  }
  fail(fmt::format("unknown value \"{}\" (expected one of: {})", s, all));
}

glm::vec3 JsonReader::vec3() const {
  if (!value_->is_array() || value_->size() != 3)
    fail(fmt::format("expected an array of 3 numbers, found {}",
                     value_->is_array() ? fmt::format("{} elements", value_->size()) : type_name()));
  return {float((*this)[0].number()), float((*this)[1].number()), float((*this)[2].number())};
}

glm::vec3 JsonReader::color() const {
  glm::vec3 c = vec3();
  for (int i = 0; i < 3; ++i)
    if (c[i] < 0) (*this)[size_t(i)].fail("colour components must be >= 0");
  return c;
}

double JsonReader::number_or(std::string_view key, double fallback) const {
  auto v = find(key);
  return v ? v->number() : fallback;
}

glm::vec3 JsonReader::vec3_or(std::string_view key, glm::vec3 fallback) const {
  auto v = find(key);
  return v ? v->vec3() : fallback;
}

glm::vec3 JsonReader::color_or(std::string_view key, glm::vec3 fallback) const {
  auto v = find(key);
  return v ? v->color() : fallback;
}

}  // namespace frameless
