#include "server/tiles/png.h"

#include <png.h>

#include <cstdint>
#include <cstring>
#include <string>

namespace rfs::server::tiles {
namespace {

// Bounds what a hostile PNG can make DecodePng allocate (1 GiB of RGBA).
constexpr png_uint_32 kMaxSidePx = 16384;

// Deflate's largest expansion: no stream of n bytes inflates to more than
// 1032 n.
constexpr uint64_t kMaxDeflateRatio = 1032;

// EncodePng levels up to this one take libpng's fast mode.
constexpr int kFastestLevel = 3;

png_image NewImage() {
  png_image image;
  std::memset(&image, 0, sizeof(image));
  image.version = PNG_IMAGE_VERSION;
  return image;
}

// Frees what libpng holds for an image being read, on every return path.
class ImageReader {
 public:
  ImageReader() : image_(NewImage()) {}
  ~ImageReader() { png_image_free(&image_); }
  ImageReader(const ImageReader&) = delete;
  ImageReader& operator=(const ImageReader&) = delete;
  png_image& image() { return image_; }

 private:
  png_image image_;
};

// Whether the chunks after the signature run, whole, to an IEND chunk. The
// simplified API stops reading after the last row of pixels, so a stream
// cut after them would otherwise decode.
bool EndsWithIend(std::string_view bytes) {
  const auto* p = reinterpret_cast<const png_byte*>(bytes.data());
  size_t pos = 8;
  while (pos + 12 <= bytes.size()) {
    const png_uint_32 length = png_get_uint_32(p + pos);
    if (length > bytes.size() - pos - 12) return false;
    if (std::memcmp(p + pos + 4, "IEND", 4) == 0) return true;
    pos += 12 + length;
  }
  return false;
}

Status NotReadable(const std::string& what) {
  return InvalidArgumentError("not a PNG this decoder reads: " + what, "png");
}

}  // namespace

StatusOr<std::string> EncodePng(const RgbaImage& image, int level) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() !=
          static_cast<size_t>(image.width) * image.height * 4) {
    return InvalidArgumentError("an RGBA image needs width * height * 4 bytes",
                                "png");
  }
  png_image png = NewImage();
  png.width = static_cast<png_uint_32>(image.width);
  png.height = static_cast<png_uint_32>(image.height);
  png.format = PNG_FORMAT_RGBA;
  if (level <= kFastestLevel) png.flags |= PNG_IMAGE_FLAG_FAST;
  png_alloc_size_t size = PNG_IMAGE_PNG_SIZE_MAX(png);
  std::string out(size, '\0');
  if (!png_image_write_to_memory(&png,
                                 out.data(),
                                 &size,
                                 /*convert_to_8_bit=*/0,
                                 image.pixels.data(),
                                 /*row_stride=*/0,
                                 /*colormap=*/nullptr)) {
    return InternalError(std::string("libpng: ") + png.message, "png");
  }
  out.resize(size);
  return out;
}

StatusOr<RgbaImage> DecodePng(std::string_view bytes) {
  ImageReader reader;
  png_image& png = reader.image();
  if (!png_image_begin_read_from_memory(&png, bytes.data(), bytes.size())) {
    return NotReadable(png.message);
  }
  if (png.width > kMaxSidePx || png.height > kMaxSidePx) {
    return NotReadable("size " + std::to_string(png.width) + "x" +
                       std::to_string(png.height));
  }
  // Pixels are at least a bit each: a header claiming more than the bytes
  // can inflate to is refused before its buffer is allocated.
  if (uint64_t{png.width} * png.height / 8 > kMaxDeflateRatio * bytes.size()) {
    return NotReadable("too few bytes for " + std::to_string(png.width) + "x" +
                       std::to_string(png.height) + " pixels");
  }
  if (!EndsWithIend(bytes)) return NotReadable("no IEND");
  png.format = PNG_FORMAT_RGBA;
  RgbaImage out(static_cast<int>(png.width), static_cast<int>(png.height));
  if (!png_image_finish_read(&png,
                             /*background=*/nullptr,
                             out.pixels.data(),
                             /*row_stride=*/0,
                             /*colormap=*/nullptr)) {
    return NotReadable(png.message);
  }
  // libpng only warns of what it can step over (a damaged ancillary chunk
  // is dropped, CRC and all); a decoder that vouches for pixels refuses it.
  if (png.warning_or_error != 0) return NotReadable(png.message);
  return out;
}

}  // namespace rfs::server::tiles
