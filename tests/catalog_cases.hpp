// The catalog's verification cases: one per primitive (and per operator form), each with an
// independent inside test and the region to sample. The harness (catalog_harness_test.cpp)
// checks, at thousands of points per case: the sign against `inside`; for exact shapes the
// distance against the brute-force distance to a densely sampled surface and |grad f| = 1 off
// the medial axis; for bounds that f never exceeds the true distance; and the declared Lipschitz
// constant on sampled pairs.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "sdfray/math/vec.hpp"

namespace sdfray::test {

struct CatalogCase {
  std::string expr;                      // a language expression, e.g. "round_box([1, 0.5, 0.5], 0.1)"
  std::function<bool(vec3)> inside;      // independent of the formula under test
  vec3 lo, hi;                           // the sampling region (z ignored for 2D shapes)
  // Optional: points on the surface, for the brute-force distance (else the harness finds the
  // surface by bisection on a grid of the field itself).
  std::function<std::vector<vec3>()> surface;
};

std::vector<CatalogCase> catalog_cases_3d();  // catalog_cases_3d.cpp
std::vector<CatalogCase> catalog_cases_2d();  // catalog_cases_2d.cpp
std::vector<CatalogCase> catalog_cases_operators();  // catalog_cases_operators.cpp

}  // namespace sdfray::test
