#include "util/json_reader.h"

#include <gtest/gtest.h>

namespace frameless {
namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(JsonReader, UnknownKeySuggestsTheNearestAllowedOne) {
  nlohmann::json doc = nlohmann::json::parse(R"({"objects": [{"radus": 1}]})");
  JsonReader root(doc, "s.json");
  std::string e = error_of([&] { root.at("objects")[0].expect_keys({"type", "radius", "center"}); });
  EXPECT_EQ(e, "s.json: /objects/0/radus: unknown key (did you mean \"radius\"?)");
}

TEST(JsonReader, UnknownKeyFarFromAnyListsTheAllowedOnes) {
  nlohmann::json doc = nlohmann::json::parse(R"({"zzzzzz": 1})");
  std::string e = error_of([&] { JsonReader(doc, "s.json").expect_keys({"camera", "lights"}); });
  EXPECT_EQ(e, "s.json: /zzzzzz: unknown key (allowed: camera, lights)");
}

TEST(JsonReader, PointerTokensAreEscaped) {
  nlohmann::json doc = nlohmann::json::parse(R"({"a/b~c": "x"})");
  std::string e = error_of([&] { JsonReader(doc, "s.json").at("a/b~c").number(); });
  EXPECT_EQ(e, "s.json: /a~1b~0c: expected a number, found string");
}

TEST(JsonReader, SyntaxErrorNamesLineColumnAndPath) {
  std::string e = error_of([] { parse_json_text("{\"objects\": [{\"radius\": 1},\n {\"radius\": NaN}]}", "s.json"); });
  EXPECT_NE(e.find("s.json:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("/objects/1/radius"), std::string::npos) << e;
  EXPECT_NE(e.find("NaN and Infinity are not numbers"), std::string::npos) << e;
}

TEST(JsonReader, TruncatedDocumentIsAnError) {
  std::string e = error_of([] { parse_json_text("{\"camera\": {\"eye\": [1, 2", "s.json"); });
  EXPECT_NE(e.find("/camera/eye/2"), std::string::npos) << e;
  EXPECT_NE(e.find("invalid JSON"), std::string::npos) << e;
}

TEST(JsonReader, OverflowingNumbersAreRejectedWithTheirPath) {
  std::string e = error_of([] { parse_json_text("{\"a\": 1,\n \"r\": 1e999}", "s.json"); });
  EXPECT_NE(e.find("s.json:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("/r: invalid JSON: number overflow"), std::string::npos) << e;
}

TEST(JsonReader, NonFiniteNumbersAreRejected) {
  nlohmann::json doc = {{"r", HUGE_VAL}};
  std::string e = error_of([&] { JsonReader(doc, "s.json").at("r").positive(); });
  EXPECT_EQ(e, "s.json: /r: the number is not finite");
}

TEST(JsonReader, RangesAreCheckedWithTheirBoundsInTheMessage) {
  nlohmann::json doc = nlohmann::json::parse(R"({"r": 0, "fov": 180, "n": 3})");
  JsonReader r(doc, "s.json");
  EXPECT_EQ(error_of([&] { r.at("r").positive(); }), "s.json: /r: 0 is out of range: must be > 0");
  EXPECT_EQ(error_of([&] { r.at("fov").number_in(0, 180, true, true); }),
            "s.json: /fov: 180 is out of range: must be in (0, 180)");
  EXPECT_EQ(r.at("n").integer_in(1, 3), 3);
}

TEST(JsonReader, Vec3NeedsExactlyThreeNumbers) {
  nlohmann::json doc = nlohmann::json::parse(R"({"a": [1, 2], "b": [1, "x", 3], "c": [1, 2, 3]})");
  JsonReader r(doc, "s.json");
  EXPECT_EQ(error_of([&] { r.at("a").vec3(); }), "s.json: /a: expected an array of 3 numbers, found 2 elements");
  EXPECT_EQ(error_of([&] { r.at("b").vec3(); }), "s.json: /b/1: expected a number, found string");
  EXPECT_EQ(r.at("c").vec3(), glm::vec3(1, 2, 3));
}

TEST(JsonReader, MissingRequiredKeyNamesItsPath) {
  nlohmann::json doc = nlohmann::json::parse(R"({"camera": {}})");
  EXPECT_EQ(error_of([&] { JsonReader(doc, "s.json").at("camera").at("eye"); }),
            "s.json: /camera/eye: missing required key");
}

}  // namespace
}  // namespace frameless
