// What GetModelInfo may show: configuration values with their secrets and
// the layout of the host's file system taken out, keeping what an operator
// needs to tell deployments apart (scheme, host, port, URL path, file name).
#pragma once

#include <map>
#include <string>
#include <string_view>

namespace grace::security {

// "https://user:pw@host:8000/v1/chat?key=abc#x" -> "https://***@host:8000/v1/chat?***".
// A value that is not scheme://... is returned as it is.
std::string RedactUrl(std::string_view url);

// A value that names a file ("/var/lib/grace/gate.model", "./x/y.csv",
// "sqlite:/data/cache.db") keeps only the file name ("gate.model",
// "sqlite:cache.db"); URLs go through RedactUrl; anything else is unchanged.
std::string RedactValue(std::string_view value);

// RedactValue on every value.
void RedactDetails(std::map<std::string, std::string>& details);

}  // namespace grace::security
