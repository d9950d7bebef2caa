#include "formats/ply_header.h"

#include <gtest/gtest.h>

namespace frameless {
namespace {

const char* kGood =
    "ply\nformat ascii 1.0\ncomment made by hand\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";

TEST(PlyHeader, TheGrammarIsAcceptedCRLFToo) {
  EXPECT_EQ(find_ply_header_problem(kGood), "");
  std::string crlf;
  for (const char* c = kGood; *c; ++c) crlf += *c == '\n' ? std::string("\r\n") : std::string(1, *c);
  EXPECT_EQ(find_ply_header_problem(crlf), "");
  EXPECT_EQ(find_ply_header_problem("ply\nformat binary_little_endian 1.0\nelement vertex 0\nend_header\n"), "");
}

TEST(PlyHeader, AnythingElseIsRefusedWithItsLine) {
  std::string good = kGood;
  auto with = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    s.replace(s.find(from), from.size(), to);
    return find_ply_header_problem(s);
  };
  // The fuzzer's hang: a mangled property line and element keyword.
  EXPECT_NE(with("property float y", "0roperty float y"), "");
  EXPECT_NE(with("element face 1", "element\x8d face 1"), "");
  EXPECT_NE(with("property list uchar int", "property lInfinityist uchar int"), "");
  EXPECT_NE(with("format ascii 1.0", "format ascii 2.0"), "");
  EXPECT_NE(with("element vertex 3", "element vertex -3"), "");
  EXPECT_NE(with("element vertex 3", "element vertex 99999999999999"), "");
  EXPECT_NE(with("end_header", "end_headerty float"), "");
  EXPECT_NE(find_ply_header_problem("ply\nformat ascii 1.0\nelement vertex 3\n"), "");
  EXPECT_NE(find_ply_header_problem("ply\nformat ascii 1.0\nproperty float x\nend_header\n"), "");
  EXPECT_NE(find_ply_header_problem(""), "");
  std::string message = with("property float y", "0roperty float y");
  EXPECT_NE(message.find("line 6"), std::string::npos) << message;
}

}  // namespace
}  // namespace frameless
