#include "ingest/importers/internal/fields.h"

#include <cstdio>

#include "core/streams.h"
#include "ingest/internal/csv.h"

namespace rfs::ingest::internal {

std::string TextPlace::ToString() const {
  return std::string(file) + ":" + std::to_string(line);
}

std::vector<std::string_view> SplitBlanks(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) fields.push_back(line.substr(start, i - start));
  }
  return fields;
}

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(line.substr(start));
      return fields;
    }
    fields.push_back(line.substr(start, comma - start));
    start = comma + 1;
  }
}

Status LineError(const TextPlace& at, std::string message) {
  return InvalidArgumentError(std::move(message), at.ToString());
}

Status FieldError(const TextPlace& at,
                  std::string_view field,
                  std::string message) {
  return InvalidArgumentError(std::move(message),
                              at.ToString() + ": " + std::string(field));
}

Status ExpectFieldCount(const TextPlace& at,
                        size_t got,
                        size_t expected,
                        std::string_view layout) {
  if (got == expected) return Status::Ok();
  std::string message = "has " + std::to_string(got) + " fields, expected " +
                        std::to_string(expected) + " ('" + std::string(layout) +
                        "')";
  if (got < expected) message += "; the line looks truncated";
  return LineError(at, std::move(message));
}

StatusOr<double> ParseDoubleAt(const TextPlace& at,
                               std::string_view field,
                               std::string_view text) {
  StatusOr<double> v = ParseDoubleField(text);
  if (!v.ok()) return FieldError(at, field, v.status().message());
  return v;
}

StatusOr<int64_t> ParseIntAt(const TextPlace& at,
                             std::string_view field,
                             std::string_view text) {
  StatusOr<int64_t> v = ParseInt64Field(text);
  if (!v.ok()) return FieldError(at, field, v.status().message());
  return v;
}

StatusOr<Time> ParseSecondsAt(const TextPlace& at,
                              std::string_view field,
                              std::string_view text) {
  StatusOr<Time> t = ParseSeconds(text);
  if (!t.ok()) return FieldError(at, field, t.status().message());
  if (t->ns() < 0) {
    return FieldError(at,
                      field,
                      "time '" + std::string(text) +
                          "' is negative; bundle times start at the epoch");
  }
  return t;
}

StatusOr<Time> ParseLogSecondsAt(const TextPlace& at,
                                 std::string_view field,
                                 std::string_view text) {
  const size_t e = text.find_first_of("eE");
  if (e == std::string_view::npos) return ParseSecondsAt(at, field, text);
  StatusOr<int64_t> exponent = ParseInt64Field(text.substr(e + 1));
  if (!exponent.ok() || *exponent < -30 || *exponent > 30) {
    return FieldError(at,
                      field,
                      "time '" + std::string(text) +
                          "' has an exponent that is not an integer within "
                          "[-30, 30]");
  }
  std::string_view mantissa = text.substr(0, e);
  std::string sign;
  if (!mantissa.empty() && (mantissa[0] == '-' || mantissa[0] == '+')) {
    if (mantissa[0] == '-') sign = "-";
    mantissa.remove_prefix(1);
  }
  const size_t dot = mantissa.find('.');
  std::string digits(mantissa.substr(0, dot));
  const int64_t int_digits = static_cast<int64_t>(digits.size());
  if (dot != std::string_view::npos) digits += mantissa.substr(dot + 1);
  if (digits.empty() ||
      digits.find_first_not_of("0123456789") != std::string::npos) {
    return FieldError(
        at, field, "time '" + std::string(text) + "' is not a number");
  }
  // The decimal point moves from after int_digits by the exponent.
  int64_t point = int_digits + *exponent;
  if (point <= 0) {
    digits.insert(0, static_cast<size_t>(1 - point), '0');
    point = 1;
  } else if (point > static_cast<int64_t>(digits.size())) {
    digits.append(static_cast<size_t>(point) - digits.size(), '0');
  }
  std::string plain = sign + digits.substr(0, static_cast<size_t>(point));
  if (static_cast<size_t>(point) < digits.size()) {
    plain += "." + digits.substr(static_cast<size_t>(point));
  }
  return ParseSecondsAt(at, field, plain);
}

Status CheckMaxRangeM(double max_range_m, std::string_view importer) {
  if (!(max_range_m > 0) || max_range_m > streams::kMaxRangeM) {
    return InvalidArgumentError("must be within (0, 100] m",
                                std::string(importer) + " import max_range_m");
  }
  return Status::Ok();
}

std::string ToSafeName(std::string name, std::string_view fallback) {
  for (char& c : name) {
    const bool ok = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                    (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!ok) c = '-';
  }
  if (name.size() > 64) name.resize(64);
  if (name.empty() || name == "." || name == "..") return std::string(fallback);
  return name;
}

StatusOr<SurveyId> ChooseSurveyId(const std::string& requested,
                                  const std::filesystem::path& input,
                                  bool input_is_file) {
  if (!requested.empty()) {
    Status s = ValidateSurveyId(requested);
    if (!s.ok()) return s.WithContext("survey id");
    return SurveyId(requested);
  }
  std::filesystem::path p = input.lexically_normal();
  if (p.filename().empty()) p = p.parent_path();  // "dir/" names "dir".
  if (p.filename() == "." || p.filename().empty())
    p = std::filesystem::absolute(p).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  std::string name = p.filename().string();
  if (input_is_file) {
    if (name.size() > 3 && name.ends_with(".gz")) name.resize(name.size() - 3);
    const size_t dot = name.rfind('.');
    if (dot != std::string::npos && dot > 0) name.resize(dot);
  }
  name = ToSafeName(std::move(name), "import");
  Status s = ValidateSurveyId(name);
  if (!s.ok()) {
    return InvalidArgumentError("cannot derive a survey id from '" +
                                input.string() + "' (" + s.message() +
                                "); pass one explicitly");
  }
  return SurveyId(name);
}

StatusOr<std::string> ReadFilePrefix(const std::filesystem::path& path,
                                     size_t max_bytes) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) return NotFoundError("cannot open", path.string());
  std::string bytes(max_bytes, '\0');
  const size_t n = std::fread(bytes.data(), 1, max_bytes, f);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) return IoError("read failed", path.string());
  bytes.resize(n);
  return bytes;
}

StatusOr<PngInfo> ReadPngInfo(const std::filesystem::path& path) {
  RFS_ASSIGN_OR_RETURN(std::string head, ReadFilePrefix(path, 26));
  // Signature (8 bytes), then the IHDR chunk: length (4), type (4), width
  // (4), height (4), bit depth (1), colour type (1).
  if (head.size() < 26 ||
      std::string_view(head).substr(0, 8) !=
          std::string_view("\x89PNG\r\n\x1a\n", 8) ||
      std::string_view(head).substr(12, 4) != "IHDR") {
    return InvalidArgumentError("not a PNG image", path.string());
  }
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (size_t i = 0; i < 4; ++i)
      v = (v << 8) | static_cast<unsigned char>(head[at + i]);
    return v;
  };
  PngInfo info;
  const uint32_t w = u32(16), h = u32(20);
  if (w == 0 || h == 0 || w > 65535 || h > 65535)
    return InvalidArgumentError("PNG with an implausible size", path.string());
  info.width_px = static_cast<int>(w);
  info.height_px = static_cast<int>(h);
  info.bit_depth = static_cast<unsigned char>(head[24]);
  info.color_type = static_cast<unsigned char>(head[25]);
  return info;
}

StatusOr<ImageSize> ReadJpegSize(const std::filesystem::path& path) {
  RFS_ASSIGN_OR_RETURN(std::string b, ReadFilePrefix(path, 256 << 10));
  auto byte = [&](size_t i) { return static_cast<unsigned char>(b[i]); };
  if (b.size() < 4 || byte(0) != 0xff || byte(1) != 0xd8)
    return InvalidArgumentError("not a JPEG image", path.string());
  size_t i = 2;
  while (i + 4 <= b.size()) {
    if (byte(i) != 0xff) break;
    const unsigned marker = byte(i + 1);
    if (marker == 0xff) {  // Fill byte before a marker.
      ++i;
      continue;
    }
    if (marker == 0xd8 || marker == 0x01 ||
        (marker >= 0xd0 && marker <= 0xd7)) {
      i += 2;  // Markers without a length.
      continue;
    }
    const size_t length = (size_t{byte(i + 2)} << 8) | byte(i + 3);
    if (length < 2) break;
    // SOF0..SOF15 except DHT (C4), JPG (C8) and DAC (CC) carry the size.
    const bool sof = marker >= 0xc0 && marker <= 0xcf && marker != 0xc4 &&
                     marker != 0xc8 && marker != 0xcc;
    if (sof) {
      if (i + 9 > b.size()) break;
      ImageSize size;
      size.height_px =
          static_cast<int>((unsigned{byte(i + 5)} << 8) | byte(i + 6));
      size.width_px =
          static_cast<int>((unsigned{byte(i + 7)} << 8) | byte(i + 8));
      if (size.width_px == 0 || size.height_px == 0) break;
      return size;
    }
    if (marker == 0xda || marker == 0xd9) break;  // Image data or end: no SOF.
    i += 2 + length;
  }
  return InvalidArgumentError(
      "JPEG image without a readable start-of-frame segment", path.string());
}

}  // namespace rfs::ingest::internal
