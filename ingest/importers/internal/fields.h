#ifndef RFS_INGEST_IMPORTERS_INTERNAL_FIELDS_H_
#define RFS_INGEST_IMPORTERS_INTERNAL_FIELDS_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/status.h"
#include "core/time.h"

namespace rfs::ingest::internal {

// Where a value of a text log came from, for error contexts.
struct TextPlace {
  std::string_view file;  // As the user knows it: "loop5.log", "rgb.txt".
  int64_t line = 0;       // 1-based.

  // "loop5.log:123".
  std::string ToString() const;
};

// The blank-separated fields of a log line (runs of spaces and tabs count as
// one separator, as strtok and sscanf treat them in the tools that wrote and
// read these logs).
std::vector<std::string_view> SplitBlanks(std::string_view line);

// The comma-separated fields of a CSV line without quoting (the fingerprint
// datasets' files): n commas give n + 1 fields, empty ones included.
std::vector<std::string_view> SplitCommas(std::string_view line);

// InvalidArgument with the context "file:line" or "file:line: field".
Status LineError(const TextPlace& at, std::string message);
Status FieldError(const TextPlace& at,
                  std::string_view field,
                  std::string message);

// InvalidArgument unless a line has exactly `expected` fields; the message
// names the layout ("FLASER n r1..rn x y theta ...") and says when a line
// looks cut short.
Status ExpectFieldCount(const TextPlace& at,
                        size_t got,
                        size_t expected,
                        std::string_view layout);

// Field parsers whose errors carry "file:line: field". Numbers are plain
// decimals (exponents allowed), finite; integers are plain decimal integers.
StatusOr<double> ParseDoubleAt(const TextPlace& at,
                               std::string_view field,
                               std::string_view text);
StatusOr<int64_t> ParseIntAt(const TextPlace& at,
                             std::string_view field,
                             std::string_view text);
// Decimal seconds, exactly (rfs::ParseSeconds); bundle times cannot be
// negative, so a negative time is refused here with its place.
StatusOr<Time> ParseSecondsAt(const TextPlace& at,
                              std::string_view field,
                              std::string_view text);
// The same, also in exponent notation ("1.13486e+09", as C's %g writes
// times), read exactly: the decimal point is moved by the exponent before
// the exact decimal parse, so 1.13486e+09 is 1134860000 s to the
// nanosecond. Exponents beyond +-30 are refused.
StatusOr<Time> ParseLogSecondsAt(const TextPlace& at,
                                 std::string_view field,
                                 std::string_view text);

// A name derived from an input's file name: `name` with every character
// outside [A-Za-z0-9._-] replaced by '-' and cut to 64 characters, or
// `fallback` when that leaves "", "." or "..".
std::string ToSafeName(std::string name, std::string_view fallback);

// InvalidArgument with the context "<importer> import max_range_m" unless
// max_range_m is within (0, streams::kMaxRangeM], the ranges a bundle holds.
Status CheckMaxRangeM(double max_range_m, std::string_view importer);

// The survey id an import writes: `requested` when not empty (checked by the
// survey id rule), otherwise one derived from the input's name: the folder
// name, or the file name without ".gz" and its extension
// ("intel-corrected.log.gz" gives "intel-corrected"), with characters outside
// [A-Za-z0-9._-] replaced by '-' and cut to 64 characters.
StatusOr<SurveyId> ChooseSurveyId(const std::string& requested,
                                  const std::filesystem::path& input,
                                  bool input_is_file);

// Reads the first `max_bytes` bytes of a file (or fewer when it is shorter).
StatusOr<std::string> ReadFilePrefix(const std::filesystem::path& path,
                                     size_t max_bytes);

// Width, height and bit depth of a PNG from its IHDR chunk.
struct PngInfo {
  int width_px = 0;
  int height_px = 0;
  int bit_depth = 0;
  int color_type = 0;  // 0 grey, 2 RGB, 3 palette, 4 grey+alpha, 6 RGBA.
};
// InvalidArgument naming the file when it is not a PNG.
StatusOr<PngInfo> ReadPngInfo(const std::filesystem::path& path);

// Width and height of a JPEG from its start-of-frame segment (read from the
// first 256 kB, where encoders put it). InvalidArgument naming the file when
// it is not a JPEG or the segment is not found there.
struct ImageSize {
  int width_px = 0;
  int height_px = 0;
};
StatusOr<ImageSize> ReadJpegSize(const std::filesystem::path& path);

}  // namespace rfs::ingest::internal

#endif  // RFS_INGEST_IMPORTERS_INTERNAL_FIELDS_H_
