// Hashing and comparison for credentials. Tokens are stored and compared as
// SHA-256 digests only, so a leaked token file does not hand out the tokens.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

#include "common/core/status.h"

namespace grace::security {

using Sha256Digest = std::array<uint8_t, 32>;

Sha256Digest Sha256(std::string_view data);
// 64 lowercase hex digits.
std::string Sha256Hex(std::string_view data);
std::string ToHex(std::span<const uint8_t> bytes);
// 64 hex digits (either case) to a digest; INVALID_ARGUMENT otherwise.
StatusOr<Sha256Digest> ParseSha256Hex(std::string_view hex);

// Equal contents, in time that depends only on the sizes (no early exit on
// the first differing byte, which would tell an attacker how much of a guess
// was right).
bool ConstantTimeEquals(std::span<const uint8_t> a, std::span<const uint8_t> b);

// A bearer token: `bytes` random bytes from OpenSSL's CSPRNG, URL-safe
// base64 without padding (43 characters for 32 bytes).
StatusOr<std::string> RandomToken(int bytes = 32);

}  // namespace grace::security
