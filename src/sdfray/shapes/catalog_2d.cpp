// The 2D primitives of the catalog beyond the thesis set (Quilez, "distance functions").
#include "sdfray/shapes/catalog_2d.hpp"
#include "sdfray/shapes/registry.hpp"

namespace sdfray {

void append_catalog_primitives_2d(std::vector<PrimitiveDef>& defs) {
  (void)defs;
}

}  // namespace sdfray
