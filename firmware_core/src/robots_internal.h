// Shared by the robot detector's step files (robots*.cc; docs/robots.md): the pixel-role tests.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "cmdash/robots.h"

namespace cmdash {
namespace robots_detail {

inline bool field_like(std::uint8_t role) {
  return role == static_cast<std::uint8_t>(PixelRole::Field) || role == static_cast<std::uint8_t>(PixelRole::Ball) ||
         role == static_cast<std::uint8_t>(PixelRole::Landmark);
}
inline bool green_or_orange(std::uint8_t role) {
  return role == static_cast<std::uint8_t>(PixelRole::Field) || role == static_cast<std::uint8_t>(PixelRole::Ball);
}
inline std::uint8_t R(PixelRole r) { return static_cast<std::uint8_t>(r); }

}  // namespace robots_detail
}  // namespace cmdash
