#include "net/access_policy.h"

#include <gtest/gtest.h>

namespace frameless::net {
namespace {

TEST(AccessPolicy, OwnOriginOnLoopbackMustBeALoopbackName) {
  AccessPolicy p;  // loopback only, no list: the server's own origin
  EXPECT_TRUE(p.origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_TRUE(p.origin_allowed("http://localhost:8080", "localhost:8080"));
  EXPECT_TRUE(p.origin_allowed("http://[::1]:8080", "[::1]:8080"));
  EXPECT_TRUE(p.origin_allowed("HTTP://LOCALHOST:8080", "localhost:8080"));
  EXPECT_TRUE(p.origin_allowed("https://127.0.0.1:8443", "127.0.0.1:8443"));
  // Another site, another port, another scheme, and DNS rebinding (the Host is the attacker's
  // name resolving to 127.0.0.1).
  EXPECT_FALSE(p.origin_allowed("https://evil.example", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("http://127.0.0.1:9999", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("http://evil.example:8080", "evil.example:8080"));
  EXPECT_FALSE(p.origin_allowed("ftp://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("null", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("http://127.0.0.1.evil.example:8080", "127.0.0.1.evil.example:8080"));
  EXPECT_FALSE(p.origin_allowed("http://", ""));
  // A program sends no Origin.
  EXPECT_TRUE(p.origin_allowed("", "127.0.0.1:8080"));
}

TEST(AccessPolicy, OwnOriginBeyondLoopbackFollowsTheHost) {
  AccessPolicy p;
  p.loopback_only = false;
  EXPECT_TRUE(p.origin_allowed("https://viz.example.org", "viz.example.org"));
  EXPECT_FALSE(p.origin_allowed("https://evil.example", "viz.example.org"));
}

TEST(AccessPolicy, AListedOriginOnly) {
  AccessPolicy p;
  p.allowed_origins = {"https://viz.example.org"};
  EXPECT_TRUE(p.origin_allowed("https://viz.example.org", "127.0.0.1:8080"));
  EXPECT_TRUE(p.origin_allowed("https://VIZ.example.org", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("http://127.0.0.1:8080", "127.0.0.1:8080"));
  EXPECT_FALSE(p.origin_allowed("https://viz.example.org.evil", "127.0.0.1:8080"));
  p.allowed_origins = {"*"};
  EXPECT_TRUE(p.origin_allowed("https://anything.example", "127.0.0.1:8080"));
}

TEST(AccessPolicy, TokensMatchExactly) {
  AccessPolicy p;
  EXPECT_TRUE(p.token_matches(""));
  EXPECT_TRUE(p.token_matches("whatever"));
  p.token = "0123456789abcdef";
  EXPECT_TRUE(p.token_required());
  EXPECT_TRUE(p.token_matches("0123456789abcdef"));
  EXPECT_FALSE(p.token_matches("0123456789abcdeF"));
  EXPECT_FALSE(p.token_matches("0123456789abcde"));
  EXPECT_FALSE(p.token_matches("0123456789abcdef0"));
  EXPECT_FALSE(p.token_matches(""));
}

TEST(AccessPolicy, TokenRules) {
  EXPECT_EQ(token_problem("0123456789abcdef"), "");
  EXPECT_EQ(token_problem("A-Za_z0.9~aaaaaaaa"), "");
  EXPECT_NE(token_problem("short"), "");
  EXPECT_NE(token_problem(std::string(257, 'a')), "");
  EXPECT_NE(token_problem("0123456789abcdef&x"), "");
  EXPECT_NE(token_problem("0123456789abcdef%20"), "");
}

TEST(AccessPolicy, LoopbackHosts) {
  for (const char* h : {"localhost", "LocalHost", "127.0.0.1", "127.1.2.3", "[::1]"}) EXPECT_TRUE(is_loopback_host(h)) << h;
  for (const char* h : {"127.0.0.256", "127.0.0", "127.0.0.1.5", "127.0.0.1x", "128.0.0.1", "::1", "[::2]", "example.org", ""})
    EXPECT_FALSE(is_loopback_host(h)) << h;
}

TEST(WebSocketQuery, SessionAndToken) {
  auto q = parse_websocket_query("");
  ASSERT_TRUE(std::holds_alternative<WebSocketQuery>(q));
  EXPECT_EQ(std::get<WebSocketQuery>(q).session, "");
  EXPECT_FALSE(std::get<WebSocketQuery>(q).token);
  q = parse_websocket_query("session=demo&token=abc");
  ASSERT_TRUE(std::holds_alternative<WebSocketQuery>(q));
  EXPECT_EQ(std::get<WebSocketQuery>(q).session, "demo");
  EXPECT_EQ(*std::get<WebSocketQuery>(q).token, "abc");
  const std::string too_long = "session=" + std::string(65, 'a');
  for (std::string bad : {"session=", "session=a%20b", "session=a&session=b", "token=a&token=b", "x=1", "session",
                          "session=../etc", too_long.c_str()})
    EXPECT_TRUE(std::holds_alternative<std::string>(parse_websocket_query(bad))) << bad;
}

}  // namespace
}  // namespace frameless::net
