// UTF-8 checks for text that comes from files and goes into protobuf string
// fields (which must be valid UTF-8: the receiving side refuses to parse the
// message otherwise) or into JSON records (nlohmann's dump throws on it).
#pragma once

#include <string>
#include <string_view>

namespace grace::core {

// True when text is well-formed UTF-8 (no overlong forms, no surrogates,
// nothing above U+10FFFF).
bool IsValidUtf8(std::string_view text);

// text with every byte that is not part of a well-formed sequence written as
// prefix + two hex digits, by default the four characters \xNN (valid text
// comes back unchanged), so it can be shown, logged and used as a key. Inside
// JSON text pass the prefix "\\\\x": the parsed string then holds \xNN.
std::string EscapeInvalidUtf8(std::string_view text, std::string_view prefix = "\\x");

}  // namespace grace::core
