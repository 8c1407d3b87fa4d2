// Axis-aligned bounds of a shape (the region where it can be inside, or near its surface),
// possibly infinite. Composed through the shape graph; used for Lipschitz bounds of twists and
// bends and for sampling regions.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "sdfray/math/vec.hpp"

namespace sdfray {

struct Bounds {
  static constexpr float kInf = std::numeric_limits<float>::infinity();
  vec3 lo{-kInf, -kInf, -kInf};
  vec3 hi{kInf, kInf, kInf};

  static Bounds everywhere() { return {}; }
  static Bounds box(vec3 lo, vec3 hi) { return {lo, hi}; }
  static Bounds centered(vec3 half) { return {-half, half}; }
  bool finite() const {
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(lo[i]) || !std::isfinite(hi[i])) return false;
    return true;
  }
  Bounds expanded(float r) const { return {lo - vec3(r), hi + vec3(r)}; }
  Bounds hull(const Bounds& o) const { return {min(lo, o.lo), max(hi, o.hi)}; }
  Bounds intersect(const Bounds& o) const { return {max(lo, o.lo), min(hi, o.hi)}; }
  vec3 corner(int i) const { return {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z}; }
  // The largest distance from the y axis (twist) or the z axis (bend) inside the bounds.
  float radius_about_y() const {
    float x = std::max(std::fabs(lo.x), std::fabs(hi.x)), z = std::max(std::fabs(lo.z), std::fabs(hi.z));
    return std::sqrt(x * x + z * z);
  }
  float radius_about_z() const {
    float x = std::max(std::fabs(lo.x), std::fabs(hi.x)), y = std::max(std::fabs(lo.y), std::fabs(hi.y));
    return std::sqrt(x * x + y * y);
  }
  float radius() const {
    float r = 0;
    for (int i = 0; i < 8; ++i) r = std::max(r, length(corner(i)));
    return r;
  }
};

}  // namespace sdfray
