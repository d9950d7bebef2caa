#pragma once
// Strict, located reading of JSON documents written by users (scene files). Every accessor
// either returns a valid value or throws a UserError naming the file, the JSON pointer of the
// offending value and the problem, so a typo never renders silently wrong.

#include <glm/vec3.hpp>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>
#include <string_view>

#include "util/user_error.h"

namespace frameless {

// Reads and parses a JSON file. A syntax error is reported with line, column and the JSON
// pointer of the value being parsed when it happened.
nlohmann::json parse_json_file(const std::string& path);
nlohmann::json parse_json_text(std::string_view text, const std::string& name);

// A view of one JSON value and where it sits. Cheap to copy; does not own the document.
class JsonReader {
 public:
  JsonReader(const nlohmann::json& value, std::string file, std::string path = "")
      : value_(&value), file_(std::move(file)), path_(std::move(path)) {}

  const std::string& file() const { return file_; }
  const std::string& path() const { return path_; }
  InputLocation location() const { return {file_, path_.empty() ? "/" : path_}; }
  const nlohmann::json& raw() const { return *value_; }

  [[noreturn]] void fail(const std::string& problem) const;

  // Objects. expect_keys rejects any key not in `allowed`, suggesting the nearest allowed one.
  void expect_object() const;
  void expect_keys(std::initializer_list<std::string_view> allowed) const;
  bool has(std::string_view key) const;
  JsonReader at(std::string_view key) const;  // required member
  std::optional<JsonReader> find(std::string_view key) const;

  // Arrays.
  void expect_array() const;
  size_t size() const;
  JsonReader operator[](size_t index) const;

  // Scalars. Numbers must be finite.
  double number() const;
  double number_in(double low, double high, bool low_open, bool high_open) const;
  double positive() const { return number_in(0.0, HUGE_VAL, true, true); }
  double non_negative() const { return number_in(0.0, HUGE_VAL, false, true); }
  int64_t integer() const;
  int64_t integer_in(int64_t low, int64_t high) const;
  bool boolean() const;
  std::string string() const;
  std::string one_of(std::initializer_list<std::string_view> choices) const;
  std::string one_of(const std::vector<std::string>& choices) const;
  glm::vec3 vec3() const;
  glm::vec3 color() const;  // three numbers, each >= 0

  // Optional members with defaults.
  double number_or(std::string_view key, double fallback) const;
  glm::vec3 vec3_or(std::string_view key, glm::vec3 fallback) const;
  glm::vec3 color_or(std::string_view key, glm::vec3 fallback) const;

 private:
  std::string child_path(std::string_view key) const;
  const char* type_name() const;

  const nlohmann::json* value_;
  std::string file_;
  std::string path_;
};

}  // namespace frameless
