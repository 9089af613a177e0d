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

// A PNG (colour type 6, 8 bits, not interlaced, marked sRGB) of `image`,
// written by libpng with the Sub filter and zlib compression `level` (0-9:
// on map tiles level 1 takes a third to a half of level 6's CPU time for
// twice its bytes; docs/api.md has the table). kInvalidArgument for an
// empty image, a pixel buffer of the wrong size or a level outside [0, 9],
// kInternal when libpng fails.
StatusOr<std::string> EncodePng(const RgbaImage& image, int level = 6);

// Decodes a PNG into 8-bit RGBA with libpng's simplified API: any colour
// type, bit depth or interlacing (grey is copied to R, G and B; alpha is 255
// where the file has none), colours converted to sRGB when the file says
// they are in another space (a gAMA chunk), so EncodePng's pixels come back
// exactly. kInvalidArgument, with libpng's reason, for malformed bytes:
// whatever libpng refuses or warns of (it only warns of a damaged ancillary
// chunk, and drops it), data cut before IEND, a side over 16384 pixels or
// more pixels than the bytes can hold.
StatusOr<RgbaImage> DecodePng(std::string_view bytes);

}  // namespace rfs::server::tiles

#endif  // RFS_SERVER_TILES_PNG_H_
