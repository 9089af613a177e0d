#ifndef RFS_SERVER_TILES_PNG_H_
#define RFS_SERVER_TILES_PNG_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace rfs::server::tiles {

// An 8-bit RGBA raster, rows top to bottom, 4 bytes a pixel (not
// premultiplied).
struct RgbaImage {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // width * height * 4

  RgbaImage() = default;
  // A transparent image.
  RgbaImage(int w, int h)
      : width(w), height(h), pixels(static_cast<size_t>(w) * h * 4, 0) {}
  uint8_t* at(int x, int y) {
    return pixels.data() + (static_cast<size_t>(y) * width + x) * 4;
  }
  const uint8_t* at(int x, int y) const {
    return pixels.data() + (static_cast<size_t>(y) * width + x) * 4;
  }
};

// A PNG (colour type 6, 8 bits, not interlaced) of `image`. Every row is
// filtered with the Sub filter (tiles are mostly flat, so differences to the
// left compress best) and deflated at zlib `level` (1 fastest .. 9
// smallest). kInvalidArgument for an empty image or a pixel buffer of the
// wrong size, kInternal when zlib fails.
StatusOr<std::string> EncodePng(const RgbaImage& image, int level = 6);

// Decodes a non-interlaced 8-bit PNG of colour type 0 (grey), 2 (RGB), 4
// (grey + alpha) or 6 (RGBA) into RGBA: what the tile tests need to read
// back pixels (and what EncodePng writes). Checks chunk CRCs. kInvalidArgument
// for anything else or malformed bytes.
StatusOr<RgbaImage> DecodePng(std::string_view bytes);

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_PNG_H_
