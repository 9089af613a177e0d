#ifndef RFS_INGEST_INTERNAL_CSV_CODEC_H_
#define RFS_INGEST_INTERNAL_CSV_CODEC_H_

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/ids.h"
#include "core/records.h"
#include "core/status.h"
#include "core/text.h"
#include "core/time.h"
#include "ingest/internal/csv.h"

// How each column value type of a stream (core/stream_traits.h) reads from
// and writes to a CSV field. Parse errors are InvalidArgument with a message
// the reader reports as file:line:field.
namespace rfs::ingest::internal {

template <typename T>
struct CsvCodec;

template <>
struct CsvCodec<Time> {
  static StatusOr<Time> Parse(std::string_view text) {
    RFS_ASSIGN_OR_RETURN(const int64_t ns, ParseInt64Field(text));
    if (ns < 0) return InvalidArgumentError("negative time");
    return Time::FromNs(ns);
  }
  static void Format(const Time& t, std::string& out) {
    out += std::to_string(t.ns());
  }
};

template <>
struct CsvCodec<int64_t> {
  static StatusOr<int64_t> Parse(std::string_view text) {
    return ParseInt64Field(text);
  }
  static void Format(int64_t v, std::string& out) { out += std::to_string(v); }
};

template <>
struct CsvCodec<int> {
  static StatusOr<int> Parse(std::string_view text) {
    RFS_ASSIGN_OR_RETURN(const int64_t v, ParseInt64Field(text));
    if (v < std::numeric_limits<int>::min() ||
        v > std::numeric_limits<int>::max()) {
      return InvalidArgumentError(std::to_string(v) +
                                  " does not fit a 32-bit integer");
    }
    return static_cast<int>(v);
  }
  static void Format(int v, std::string& out) { out += std::to_string(v); }
};

template <>
struct CsvCodec<double> {
  static StatusOr<double> Parse(std::string_view text) {
    return ParseDoubleField(text);
  }
  static void Format(double v, std::string& out) { out += FormatDouble(v); }
};

// An empty field is an absent value.
template <>
struct CsvCodec<std::optional<double>> {
  static StatusOr<std::optional<double>> Parse(std::string_view text) {
    if (text.empty()) return std::optional<double>();
    RFS_ASSIGN_OR_RETURN(const double v, ParseDoubleField(text));
    return std::optional<double>(v);
  }
  static void Format(const std::optional<double>& v, std::string& out) {
    if (v) out += FormatDouble(*v);
  }
};

// Stored and shown as text: a field that is not UTF-8 must be written escaped
// by the recorder.
template <>
struct CsvCodec<std::string> {
  static StatusOr<std::string> Parse(std::string_view text) {
    if (!IsValidUtf8(text))
      return InvalidArgumentError("is not UTF-8: '" + std::string(text) + "'");
    return std::string(text);
  }
  static void Format(const std::string& v, std::string& out) {
    out += CsvEscape(v);
  }
};

template <>
struct CsvCodec<MotorCommandKind> {
  static StatusOr<MotorCommandKind> Parse(std::string_view text) {
    return ParseMotorCommand(text);
  }
  static void Format(MotorCommandKind v, std::string& out) {
    out += MotorCommandName(v);
  }
};

template <>
struct CsvCodec<Bssid> {
  static StatusOr<Bssid> Parse(std::string_view text) {
    return Bssid::Parse(text);
  }
  static void Format(const Bssid& v, std::string& out) { out += v.ToString(); }
};

// Space-separated beams; an empty field is a scan without beams (which the
// stream's bounds refuse). Parsing stops at the first bad beam or one past
// the scan limit, so a hostile row cannot grow without bound.
template <>
struct CsvCodec<std::vector<float>> {
  static StatusOr<std::vector<float>> Parse(std::string_view text,
                                            size_t max_values = 1 << 20) {
    std::vector<float> out;
    while (!text.empty() && out.size() <= max_values) {
      const size_t sp = text.find(' ');
      auto v = ParseDoubleField(text.substr(0, sp));
      if (!v.ok()) {
        return InvalidArgumentError("beam " + std::to_string(out.size()) +
                                    ": " + v.status().message());
      }
      out.push_back(static_cast<float>(*v));
      if (sp == std::string_view::npos) break;
      text.remove_prefix(sp + 1);
    }
    return out;
  }
  static void Format(const std::vector<float>& v, std::string& out) {
    for (size_t i = 0; i < v.size(); ++i) {
      if (i > 0) out += ' ';
      out += FormatFloat(v[i]);
    }
  }
};

}  // namespace rfs::ingest::internal

#endif  // RFS_INGEST_INTERNAL_CSV_CODEC_H_
