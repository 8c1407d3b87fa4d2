// Formulas of the 3D catalog primitives, generic over the number type (see primitives.hpp).
#pragma once

#include "sdfray/shapes/primitives.hpp"

namespace sdfray::prim {}  // namespace sdfray::prim
