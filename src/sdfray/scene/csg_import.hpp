// Import of CSG-JSON trees (the format of the LipschitzPruning scenes: molecule.json,
// trees.json). A document is one node object:
//   {"nodeType": "binaryOperator", "blendMode": "union" | "sub" | "inter", "blendRadius": k,
//    "leftChild": {...}, "rightChild": {...}, "matrix": [12 numbers]}
//   {"nodeType": "primitive", "primitiveType": "sphere" | "box" | "cylinder" | "cone",
//    its sizes, "color": [r, g, b], "matrix": [12 numbers]}
// Every matrix is a 3 x 4 row-major affine map from its parent's coordinates to its own, so a
// primitive sees p_local = M_primitive * ... * M_root * [p, 1]. The tree becomes a Shape graph
// (translations as Translate nodes, other maps as Affine nodes), one material per distinct
// colour, and a scene whose camera frames the model's box (`aabb_min`/`aabb_max` when given).
// Any depth loads: the walk over the document is iterative. docs/cli.md has the whole format.
#pragma once

#include <cstddef>
#include <string>

#include "sdfray/lang/evaluate.hpp"

namespace sdfray {

struct CsgImportInfo {
  size_t nodes = 0;       // JSON nodes (primitives and operators)
  size_t primitives = 0;  // primitive nodes
  int depth = 0;          // the longest root-to-leaf path, in edges
  size_t materials = 0;   // distinct colours
};

LoadResult load_csg_json_file(const std::string& path, CsgImportInfo* info = nullptr);
LoadResult load_csg_json_text(const std::string& name, const std::string& text,
                              CsgImportInfo* info = nullptr);

// The importer's box: half-sizes (hx, hy, hz), the corner radii of its xz section (x > 0, z > 0;
// x > 0, z <= 0; x <= 0, z > 0; x <= 0, z <= 0), and the edge rounding above and below y = 0.
const PrimitiveDef& csg_box_primitive();

}  // namespace sdfray
