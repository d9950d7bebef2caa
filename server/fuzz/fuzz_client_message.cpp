// libFuzzer target: everything the service parses from a client before and after the upgrade,
// the JSON messages, the /ws query and the Origin and token checks. Nothing may crash, hang or
// throw; every refusal must say why.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "net/access_policy.h"
#include "net/protocol.h"
#include "util/check.h"

using namespace frameless::net;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  auto parsed = parse_client_message(text);
  if (auto* error = std::get_if<ProtocolError>(&parsed)) FRAMELESS_CHECK(!error->message.empty());
  // The same bytes as a query, and split in two as an Origin and a Host.
  auto query = parse_websocket_query(text);
  if (auto* problem = std::get_if<std::string>(&query)) FRAMELESS_CHECK(!problem->empty());
  const size_t cut = text.find('\n');
  std::string_view origin = text.substr(0, cut);
  std::string_view host = cut == std::string_view::npos ? std::string_view{} : text.substr(cut + 1);
  AccessPolicy loopback;
  (void)loopback.origin_allowed(origin, host);
  AccessPolicy listed;
  listed.allowed_origins = {"https://viz.example.org"};
  listed.token = "0123456789abcdef";
  (void)listed.origin_allowed(origin, host);
  (void)listed.token_matches(host);
  (void)token_problem(text);
  (void)is_loopback_host(text);
  return 0;
}
