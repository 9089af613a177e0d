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

void AppendToString(png_structp png, png_bytep data, png_size_t n) {
  static_cast<std::string*>(png_get_io_ptr(png))
      ->append(reinterpret_cast<const char*>(data), n);
}

void NoFlush(png_structp) {}

// libpng's errors end in a longjmp back to WriteRgba's setjmp.
[[noreturn]] void KeepErrorAndJump(png_structp png, png_const_charp message) {
  std::strncpy(static_cast<char*>(png_get_error_ptr(png)), message, 255);
  png_longjmp(png, 1);
}

void IgnoreWarning(png_structp, png_const_charp) {}

// Writes `image` to `out` with the Sub filter (the one that suits tiles'
// flat runs of colour: each byte minus its left neighbour) and zlib `level`.
// libpng reports errors by longjmp, which skips destructors: only trivially
// destructible locals live here. On failure `error` (256 bytes) says why.
bool WriteRgba(const RgbaImage& image,
               int level,
               std::string& out,
               char* error) {
  png_structp png = png_create_write_struct(
      PNG_LIBPNG_VER_STRING, error, KeepErrorAndJump, IgnoreWarning);
  if (png == nullptr) return false;
  png_infop info = png_create_info_struct(png);
  if (info == nullptr || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &out, AppendToString, NoFlush);
  png_set_IHDR(png,
               info,
               static_cast<png_uint_32>(image.width),
               static_cast<png_uint_32>(image.height),
               8,
               PNG_COLOR_TYPE_RGBA,
               PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT,
               PNG_FILTER_TYPE_DEFAULT);
  png_set_sRGB(png, info, PNG_sRGB_INTENT_PERCEPTUAL);
  png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
  png_set_compression_level(png, level);
  png_write_info(png, info);
  const size_t stride = static_cast<size_t>(image.width) * 4;
  for (int y = 0; y < image.height; ++y) {
    png_write_row(png, image.pixels.data() + stride * static_cast<size_t>(y));
  }
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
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
  if (level < 0 || level > 9) {
    return InvalidArgumentError("level must be within [0, 9]", "png");
  }
  std::string out;
  char error[256] = "out of memory";
  if (!WriteRgba(image, level, out, error)) {
    return InternalError(std::string("libpng: ") + error, "png");
  }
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
