#ifndef RFS_CORE_TIME_H_
#define RFS_CORE_TIME_H_

#include <cmath>
#include <compare>
#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace rfs {

// A span of time in integer nanoseconds.
class Duration {
 public:
  constexpr Duration() = default;
  static constexpr Duration FromNs(int64_t ns) { return Duration(ns); }
  // Rounds to the nearest nanosecond.
  static Duration FromSeconds(double s) {
    return Duration(std::llround(s * 1e9));
  }
  static constexpr Duration FromMilliseconds(int64_t ms) {
    return Duration(ms * 1'000'000);
  }

  constexpr int64_t ns() const { return ns_; }
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }

  constexpr auto operator<=>(const Duration&) const = default;
  constexpr Duration operator+(Duration o) const {
    return Duration(ns_ + o.ns_);
  }
  constexpr Duration operator-(Duration o) const {
    return Duration(ns_ - o.ns_);
  }
  constexpr Duration operator-() const { return Duration(-ns_); }
  constexpr Duration& operator+=(Duration o) {
    ns_ += o.ns_;
    return *this;
  }

 private:
  constexpr explicit Duration(int64_t ns) : ns_(ns) {}
  int64_t ns_ = 0;
};

// A point in time: int64 nanoseconds since the Unix epoch (UTC). The one time
// type of rfsurvey; every conversion to and from seconds happens here.
class Time {
 public:
  constexpr Time() = default;
  static constexpr Time FromNs(int64_t ns_since_epoch) {
    return Time(ns_since_epoch);
  }
  // Seconds since the epoch, as in TUM and CARMEN logs. A double holds about
  // 0.24 us at today's epoch seconds, so sub-microsecond digits of such inputs
  // are lost (the logs carry none).
  static Time FromSeconds(double s) { return Time(std::llround(s * 1e9)); }

  constexpr int64_t ns() const { return ns_; }
  constexpr double seconds() const { return static_cast<double>(ns_) * 1e-9; }

  constexpr auto operator<=>(const Time&) const = default;
  constexpr Time operator+(Duration d) const { return Time(ns_ + d.ns()); }
  constexpr Time operator-(Duration d) const { return Time(ns_ - d.ns()); }
  constexpr Duration operator-(Time o) const {
    return Duration::FromNs(ns_ - o.ns_);
  }

 private:
  constexpr explicit Time(int64_t ns) : ns_(ns) {}
  int64_t ns_ = 0;
};

// "1305031102.175304000": seconds with nine decimals, exact (no floating
// point).
std::string FormatSeconds(Time t);

// Parses decimal seconds since the epoch ("1305031102.175304", "-0.5", "12")
// exactly, digit by digit, so log timestamps keep every digit that a double
// would round away. Digits past the ninth decimal are rounded half up.
// InvalidArgument for anything else (exponents, blanks, overflow).
StatusOr<Time> ParseSeconds(std::string_view text);

// The current wall-clock time.
Time Now();

// "Sun, 06 Nov 1994 08:49:37 GMT" (RFC 9110 IMF-fixdate), for HTTP headers.
std::string HttpDate(Time t);
// "2011-05-10T12:38:22.175304Z" (RFC 3339, UTC, microseconds), for JSON.
std::string Rfc3339(Time t);

}  // namespace rfs

#endif  // RFS_CORE_TIME_H_
