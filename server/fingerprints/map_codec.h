#ifndef RFS_SERVER_FINGERPRINTS_MAP_CODEC_H_
#define RFS_SERVER_FINGERPRINTS_MAP_CODEC_H_

#include <string>
#include <string_view>

#include "core/status.h"
#include "fingerprint/fingerprint_map.h"

namespace rfs::server::fingerprints {

// A fingerprint map as stored (fingerprint_maps.map_cbor) and exported
// (`rfsurvey fingerprint export`): CBOR, or the same document as JSON for
// people and other tools. The document is versioned ("format":
// "rfsurvey-fingerprint-map", "version": 1); docs/storage.md lists its
// fields. Histogram counts are kept exactly (float32 values).
std::string EncodeMapCbor(const fingerprint::FingerprintMap& map);
std::string EncodeMapJson(const fingerprint::FingerprintMap& map);

// Decodes either encoding (JSON when the bytes start with '{'), then checks
// FingerprintMap::Validate. InvalidArgument naming the element that is wrong
// ("sites[3].aps[0].snr_counts").
StatusOr<fingerprint::FingerprintMap> DecodeMap(std::string_view bytes);

}  // namespace rfs::server::fingerprints

#endif  // RFS_SERVER_FINGERPRINTS_MAP_CODEC_H_
