#include "core/time.h"

#include <chrono>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <ctime>

namespace rfs {

std::string FormatSeconds(Time t) {
  const int64_t ns = t.ns();
  const bool negative = ns < 0;
  // Work on the magnitude in unsigned arithmetic so INT64_MIN does not
  // overflow.
  const uint64_t mag = negative ? static_cast<uint64_t>(-(ns + 1)) + 1
                                : static_cast<uint64_t>(ns);
  char buf[48];
  std::snprintf(buf,
                sizeof(buf),
                "%s%" PRIu64 ".%09" PRIu64,
                negative ? "-" : "",
                mag / 1'000'000'000u,
                mag % 1'000'000'000u);
  return buf;
}

StatusOr<Time> ParseSeconds(std::string_view text) {
  auto bad = [&](const char* why) {
    return InvalidArgumentError(
        "time '" + std::string(text) + "' " + why +
        "; expected decimal seconds like 1305031102.175304");
  };
  size_t i = 0;
  bool negative = false;
  if (i < text.size() && (text[i] == '-' || text[i] == '+'))
    negative = text[i++] == '-';
  int64_t seconds = 0;
  size_t int_digits = 0;
  constexpr int64_t kMaxSeconds =
      9'000'000'000;  // Keeps seconds * 1e9 inside int64.
  for (; i < text.size() && text[i] >= '0' && text[i] <= '9';
       ++i, ++int_digits) {
    seconds = seconds * 10 + (text[i] - '0');
    if (seconds > kMaxSeconds) return bad("is out of range");
  }
  int64_t frac_ns = 0;
  size_t frac_digits = 0;
  bool round_up = false;
  if (i < text.size() && text[i] == '.') {
    for (++i; i < text.size() && text[i] >= '0' && text[i] <= '9';
         ++i, ++frac_digits) {
      if (frac_digits < 9) {
        frac_ns = frac_ns * 10 + (text[i] - '0');
      } else if (frac_digits == 9) {
        round_up = text[i] >= '5';
      }
    }
  }
  if (int_digits + frac_digits == 0) return bad("has no digits");
  if (i != text.size()) return bad("has trailing characters");
  for (size_t k = frac_digits; k < 9; ++k) frac_ns *= 10;
  int64_t ns = seconds * 1'000'000'000 + frac_ns + (round_up ? 1 : 0);
  return Time::FromNs(negative ? -ns : ns);
}

std::string HttpDate(Time t) {
  const std::time_t secs = static_cast<std::time_t>(
      t.ns() >= 0 ? t.ns() / 1'000'000'000 : (t.ns() + 1) / 1'000'000'000 - 1);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%a, %d %b %Y %H:%M:%S GMT", &tm);
  return buf;
}

std::string Rfc3339(Time t) {
  const int64_t ns = t.ns();
  int64_t secs = ns / 1'000'000'000;
  int64_t frac_ns = ns % 1'000'000'000;
  if (frac_ns < 0) {
    frac_ns += 1'000'000'000;
    --secs;
  }
  const std::time_t tt = static_cast<std::time_t>(secs);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::strftime(buf, sizeof(buf), "%Y-%m-%dT%H:%M:%S", &tm);
  char out[80];
  std::snprintf(out,
                sizeof out,
                "%s.%06lldZ",
                buf,
                static_cast<long long>(frac_ns / 1000));
  return out;
}

Time Now() {
  return Time::FromNs(std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now().time_since_epoch())
                          .count());
}

}  // namespace rfs
