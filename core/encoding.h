#ifndef RFS_CORE_ENCODING_H_
#define RFS_CORE_ENCODING_H_

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs {

// Standard base64 with padding (RFC 4648 section 4), as tus uses for
// Upload-Metadata values and Upload-Checksum digests.
std::string Base64Encode(std::string_view bytes);
// Strict: padding required, no whitespace; nullopt for anything else.
std::optional<std::string> Base64Decode(std::string_view text);
// URL-safe base64 without padding (RFC 4648 section 5), for tokens.
std::string Base64UrlEncode(std::string_view bytes);

// `n` bytes from OpenSSL's CSPRNG. kInternal when it cannot be seeded.
StatusOr<std::string> RandomBytes(size_t n);
// 2n lower-case hex digits of RandomBytes(n).
StatusOr<std::string> RandomHex(size_t n);
std::string HexEncode(std::string_view bytes);

}  // namespace rfs

#endif  // RFS_CORE_ENCODING_H_
