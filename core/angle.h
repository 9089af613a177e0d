#ifndef RFS_CORE_ANGLE_H_
#define RFS_CORE_ANGLE_H_

#include <cmath>
#include <numbers>

namespace rfs {

inline constexpr double kDegPerRad = 180.0 / std::numbers::pi;
inline constexpr double kRadPerDeg = std::numbers::pi / 180.0;

template <typename T>
constexpr T DegToRad(T deg) {
  return deg * T(std::numbers::pi / 180.0);
}
template <typename T>
constexpr T RadToDeg(T rad) {
  return rad * T(180.0 / std::numbers::pi);
}

// Wraps an angle to [-pi, pi). Written with floor so that it works for Ceres
// Jets (found by ADL) and takes constant time for any input.
template <typename T>
T NormalizeAngle(const T& angle_rad) {
  using std::floor;
  const T two_pi = T(2.0 * std::numbers::pi);
  return angle_rad - two_pi * floor((angle_rad + T(std::numbers::pi)) / two_pi);
}

}  // namespace rfs

#endif  // RFS_CORE_ANGLE_H_
