#include "common/security/redaction.h"

namespace grace::security {
namespace {

bool LooksLikePath(std::string_view v) {
  return v.starts_with('/') || v.starts_with("./") || v.starts_with("../") || v.starts_with("~/");
}

std::string BaseName(std::string_view path) {
  while (path.size() > 1 && path.back() == '/') path.remove_suffix(1);
  const size_t slash = path.rfind('/');
  return std::string(slash == std::string_view::npos ? path : path.substr(slash + 1));
}

}  // namespace

std::string RedactUrl(std::string_view url) {
  const size_t scheme_end = url.find("://");
  if (scheme_end == std::string_view::npos || scheme_end == 0) return std::string(url);
  const size_t authority_begin = scheme_end + 3;
  size_t authority_end = url.find_first_of("/?#", authority_begin);
  if (authority_end == std::string_view::npos) authority_end = url.size();
  std::string_view authority = url.substr(authority_begin, authority_end - authority_begin);
  std::string out(url.substr(0, authority_begin));
  // User info (a password, an API key put into the URL) is replaced, not
  // dropped, so an operator sees that the URL carries credentials.
  if (const size_t at = authority.rfind('@'); at != std::string_view::npos) {
    out += "***@";
    authority.remove_prefix(at + 1);
  }
  out += authority;
  std::string_view rest = url.substr(authority_end);
  const size_t query = rest.find_first_of("?#");
  out += rest.substr(0, query);
  // Query strings carry keys and signatures (?api-key=, ?sig=).
  if (query != std::string_view::npos && rest[query] == '?') out += "?***";
  return out;
}

std::string RedactValue(std::string_view value) {
  if (value.find("://") != std::string_view::npos) return RedactUrl(value);
  if (LooksLikePath(value)) return BaseName(value);
  // kind:PATH, as in "sqlite:/var/cache/grace/llm.db".
  const size_t colon = value.find(':');
  if (colon != std::string_view::npos && colon > 0 && LooksLikePath(value.substr(colon + 1))) {
    return std::string(value.substr(0, colon + 1)) + BaseName(value.substr(colon + 1));
  }
  return std::string(value);
}

void RedactDetails(std::map<std::string, std::string>& details) {
  for (auto& [key, value] : details) value = RedactValue(value);
}

}  // namespace grace::security
