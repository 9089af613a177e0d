#include "server/tiles/png.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstdlib>
#include <cstring>

namespace rfs::server::tiles {
namespace {

constexpr std::array<uint8_t, 8> kSignature = {
    0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

void PutU32(std::string& out, uint32_t v) {
  out += static_cast<char>(v >> 24);
  out += static_cast<char>(v >> 16);
  out += static_cast<char>(v >> 8);
  out += static_cast<char>(v);
}

uint32_t GetU32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) |
         (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

void PutChunk(std::string& out, const char type[4], std::string_view data) {
  PutU32(out, static_cast<uint32_t>(data.size()));
  const size_t start = out.size();
  out.append(type, 4);
  out.append(data);
  const uLong crc = crc32(0L,
                          reinterpret_cast<const Bytef*>(out.data() + start),
                          static_cast<uInt>(out.size() - start));
  PutU32(out, static_cast<uint32_t>(crc));
}

uint8_t Paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a);
  const int pb = std::abs(p - b);
  const int pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return static_cast<uint8_t>(a);
  if (pb <= pc) return static_cast<uint8_t>(b);
  return static_cast<uint8_t>(c);
}

}  // namespace

StatusOr<std::string> EncodePng(const RgbaImage& image, int level) {
  if (image.width <= 0 || image.height <= 0 ||
      image.pixels.size() !=
          static_cast<size_t>(image.width) * image.height * 4) {
    return InvalidArgumentError("an RGBA image needs width * height * 4 bytes",
                                "png");
  }
  const size_t stride = static_cast<size_t>(image.width) * 4;
  std::string raw;
  raw.resize((stride + 1) * image.height);
  for (int y = 0; y < image.height; ++y) {
    const uint8_t* row = image.pixels.data() + stride * y;
    char* out = raw.data() + (stride + 1) * y;
    out[0] = 1;  // Sub.
    for (size_t i = 0; i < stride; ++i) {
      const uint8_t left = i >= 4 ? row[i - 4] : 0;
      out[i + 1] = static_cast<char>(static_cast<uint8_t>(row[i] - left));
    }
  }
  uLongf packed_size = compressBound(static_cast<uLong>(raw.size()));
  std::string packed(packed_size, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(packed.data()),
                           &packed_size,
                           reinterpret_cast<const Bytef*>(raw.data()),
                           static_cast<uLong>(raw.size()),
                           std::clamp(level, 1, 9));
  if (rc != Z_OK) return InternalError("zlib compress2 failed", "png");
  packed.resize(packed_size);

  std::string out(reinterpret_cast<const char*>(kSignature.data()),
                  kSignature.size());
  std::string ihdr;
  PutU32(ihdr, static_cast<uint32_t>(image.width));
  PutU32(ihdr, static_cast<uint32_t>(image.height));
  ihdr += static_cast<char>(8);  // Bit depth.
  ihdr += static_cast<char>(6);  // RGBA.
  ihdr += std::string(3, '\0');  // Deflate, adaptive filters, no interlace.
  PutChunk(out, "IHDR", ihdr);
  PutChunk(out, "IDAT", packed);
  PutChunk(out, "IEND", {});
  return out;
}

StatusOr<RgbaImage> DecodePng(std::string_view bytes) {
  auto bad = [](std::string what) {
    return InvalidArgumentError("not a PNG this decoder reads: " + what, "png");
  };
  if (bytes.size() < kSignature.size() ||
      std::memcmp(bytes.data(), kSignature.data(), kSignature.size()) != 0) {
    return bad("no PNG signature");
  }
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t pos = kSignature.size();
  uint32_t width = 0, height = 0;
  int colour = -1;
  std::string idat;
  bool ended = false;
  while (pos + 12 <= bytes.size() && !ended) {
    const uint32_t length = GetU32(p + pos);
    if (length > bytes.size() - pos - 12)
      return bad("a chunk runs past the end");
    const std::string_view type(bytes.data() + pos + 4, 4);
    const unsigned char* data = p + pos + 8;
    const uint32_t crc = GetU32(data + length);
    if (crc32(0L, p + pos + 4, length + 4) != crc) return bad("CRC mismatch");
    if (type == "IHDR") {
      if (length != 13) return bad("IHDR length");
      width = GetU32(data);
      height = GetU32(data + 4);
      if (data[8] != 8) return bad("bit depth other than 8");
      colour = data[9];
      if (data[12] != 0) return bad("interlaced");
    } else if (type == "IDAT") {
      idat.append(reinterpret_cast<const char*>(data), length);
    } else if (type == "IEND") {
      ended = true;
    }
    pos += 12 + length;
  }
  if (!ended) return bad("no IEND");
  int channels = 0;
  switch (colour) {
    case 0:
      channels = 1;
      break;
    case 2:
      channels = 3;
      break;
    case 4:
      channels = 2;
      break;
    case 6:
      channels = 4;
      break;
    default:
      return bad("colour type " + std::to_string(colour));
  }
  if (width == 0 || height == 0 || width > 16384 || height > 16384) {
    return bad("size " + std::to_string(width) + "x" + std::to_string(height));
  }
  const size_t stride = static_cast<size_t>(width) * channels;
  uLongf raw_size = static_cast<uLongf>((stride + 1) * height);
  std::vector<uint8_t> raw(raw_size);
  if (uncompress(raw.data(),
                 &raw_size,
                 reinterpret_cast<const Bytef*>(idat.data()),
                 static_cast<uLong>(idat.size())) != Z_OK ||
      raw_size != raw.size()) {
    return bad("bad image data");
  }
  std::vector<uint8_t> prev(stride, 0), cur(stride);
  RgbaImage img(static_cast<int>(width), static_cast<int>(height));
  for (uint32_t y = 0; y < height; ++y) {
    const uint8_t* in = raw.data() + (stride + 1) * y;
    const uint8_t filter = in[0];
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<size_t>(channels) ? cur[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= static_cast<size_t>(channels) ? prev[i - channels] : 0;
      int predictor = 0;
      switch (filter) {
        case 0:
          predictor = 0;
          break;
        case 1:
          predictor = a;
          break;
        case 2:
          predictor = b;
          break;
        case 3:
          predictor = (a + b) / 2;
          break;
        case 4:
          predictor = Paeth(a, b, c);
          break;
        default:
          return bad("filter type " + std::to_string(filter));
      }
      cur[i] = static_cast<uint8_t>(in[i + 1] + predictor);
    }
    for (uint32_t x = 0; x < width; ++x) {
      const uint8_t* s = cur.data() + static_cast<size_t>(x) * channels;
      uint8_t* d = img.at(static_cast<int>(x), static_cast<int>(y));
      switch (channels) {
        case 1:
          d[0] = d[1] = d[2] = s[0];
          d[3] = 255;
          break;
        case 2:
          d[0] = d[1] = d[2] = s[0];
          d[3] = s[1];
          break;
        case 3:
          d[0] = s[0];
          d[1] = s[1];
          d[2] = s[2];
          d[3] = 255;
          break;
        default:
          std::memcpy(d, s, 4);
          break;
      }
    }
    std::swap(prev, cur);
  }
  return img;
}

}  // namespace rfs::server::tiles
