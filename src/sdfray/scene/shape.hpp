// The shape graph: what a scene's `scene = ...` denotes. Nodes are immutable and shared;
// each knows its dimension, its parameters and its Lipschitz bound. eval_shape<T> (below)
// evaluates the graph directly over any number type: over float it is the direct reference
// evaluation, over Sym it lowers the graph to a tape (scene/lower.hpp).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "sdfray/ir/opcodes.hpp"
#include "sdfray/math/bounds.hpp"
#include "sdfray/shapes/registry.hpp"

namespace sdfray {

struct SourceLoc {
  int line = 0, col = 0;
};

// An expression of a custom field, warp or displacement, over the point `p` of its lambda
// (VarX/VarY/VarZ are p's components). Built by the language from `p => ...`.
struct Expr {
  Op op = Op::Const;
  float imm = 0.f;
  std::shared_ptr<const Expr> a, b, c;
};
using ExprPtr = std::shared_ptr<const Expr>;

enum class NodeKind {
  Primitive,
  Union,
  Intersection,
  Difference,
  Xor,
  SmoothUnion,         // params: k, kernel (SmoothKernel; absent: polynomial)
  SmoothIntersection,  // params: k, kernel
  SmoothDifference,    // params: k, kernel
  Translate,           // params: t (3)
  Transform,           // params: 3x3 object_from_world, row-major (rotations)
  Scale,               // params: s (uniform)
  ScaleAxes,           // params: sx, sy, sz (a bound: the distance times min(s))
  Affine,              // params: 3x4 local_from_world [A | t] row-major, then 1 / sigma_max(A)
  Mirror,              // params: unit n (3): the half-space n.p >= 0 and its image
  Reflect,             // params: unit n (3), h: the image across n.p + h = 0
  Twist,               // params: k
  Bend,                // params: k
  Round,               // params: r
  Onion,               // params: t
  Elongate,            // params: h (3), form (ElongateForm; absent: clamp)
  Repeat,              // params: period (3), mirrored (1: every other cell mirrored; absent: 0)
  RepeatLimited,       // params: period (3), count (3)
  RepeatPolar,         // params: n
  Extrude,             // params: h
  Revolve,             // params: offset
  Material,            // material id
  Field,               // expr[0]
  Warp,                // expr[0..2]: the new point
  Displace,            // expr[0]: added to the distance
};

// The smooth booleans' kernels, each scaled so that where a = b it lowers min(a, b) by k / 4.
enum class SmoothKernel { Poly = 0, Exp = 1, Root = 2 };
// Elongation: Clamp evaluates the child at p - clamp(p, -h, h) (constant inside the stretched
// core); Exact adds the depth into that core, min(max_i(|p_i| - h_i), 0), at max(|p| - h, 0)
// folded back onto p's side, which keeps the interior distance right.
enum class ElongateForm { Clamp = 0, Exact = 1 };

// The smooth minimum of a and b by kernel (poly: smooth_min; the others over plain ops, carried
// by a SmoothMin of width k so that material blending follows the same factor).
template <class T>
T smooth_min_kernel(const T& a, const T& b, float k, SmoothKernel kernel);

struct Shape;
using ShapePtr = std::shared_ptr<const Shape>;

struct Shape {
  Shape() = default;
  Shape(const Shape&) = default;
  Shape(Shape&&) = default;
  Shape& operator=(const Shape&) = default;
  Shape& operator=(Shape&&) = default;
  // Frees the subtrees it alone holds one node at a time, not one stack frame per level: a
  // CSG-JSON chain of 200,000 unions overflowed the stack as it was freed.
  ~Shape();

  NodeKind kind = NodeKind::Primitive;
  int dim = 3;
  const PrimitiveDef* prim = nullptr;
  std::vector<float> params;
  std::vector<ShapePtr> children;
  int material = 0;
  ExprPtr expr[3];
  // The Lipschitz bound of this node's field, composed from its children at construction
  // (kUnknownLipschitz where it depends on a custom expression with no declared bound; see
  // scene/lipschitz.hpp for the estimate that fills those in).
  float lipschitz = 1.f;
  bool exact = true;  // the node is an exact distance (as far as is known)
  Bounds bounds;      // where the shape can be (inside, or on its surface)
  // How far the blends below this node can lower its value under the least of its
  // primitives' (as a distance), so that its bounds are theirs widened by it; -1 unknown.
  // Primitives 0. A chain of smooth unions adding one exact shape at a time lowers the value
  // by at most its largest k, however long the chain (docs/design.md (h)).
  float blend = 0.f;
  SourceLoc loc;
};

constexpr float kUnknownLipschitz = -1.f;

std::string_view node_kind_name(NodeKind kind);

// The Lipschitz factor of a twist or bend of strength k over a region of radius r about its
// axis: the largest singular value of the domain map's Jacobian, (a + sqrt(a^2 + 4)) / 2 with
// a = |k| r. (The often-quoted sqrt(1 + a^2) is the norm of one column only: it is smaller.)
float twist_lipschitz(float k, float r);
// A twist's or bend's bound is taken over kAxisMargin times its shape's radius about the axis
// (the twisted field's slope grows without bound away from the axis).
constexpr float kAxisMargin = 1.1f;

// Constructors that fill in the bookkeeping (dimension, Lipschitz bound, exactness).
ShapePtr make_primitive(const PrimitiveDef* def, std::vector<float> params, SourceLoc loc = {});
ShapePtr make_node(NodeKind kind, std::vector<ShapePtr> children, std::vector<float> params = {},
                   SourceLoc loc = {});
ShapePtr make_material(ShapePtr child, int material, SourceLoc loc = {});
// A general affine change of coordinates: the child is evaluated at q = A p + t (`m` is [A | t],
// 3 x 4, row-major: local from world) and its value divided by sigma_max(A), the largest
// singular value. |q - q'| <= sigma_max |p - p'|, so the local distance over sigma_max never
// exceeds the world distance: a bound with the child's Lipschitz constant, exact when A is
// orthogonal (a rigid map, sigma_max = sigma_min = 1). Returns null when A is singular.
ShapePtr make_affine(ShapePtr child, const float m[12], SourceLoc loc = {});
// The singular values of a 3 x 3 row-major matrix, largest first.
void singular_values3(const double a[9], double out[3]);
ShapePtr make_field(int dim, ExprPtr e, float lipschitz, bool declared, SourceLoc loc = {});
ShapePtr make_warp(ShapePtr child, ExprPtr x, ExprPtr y, ExprPtr z, float lipschitz,
                   SourceLoc loc = {});
ShapePtr make_displace(ShapePtr child, ExprPtr e, float lipschitz, SourceLoc loc = {});

// Direct evaluation, instantiated for float, Dual and Sym (shape.cpp).
template <class T>
T eval_shape(const Shape& s, const vec<3, T>& p);

// Number of nodes reachable (shared nodes counted once) and depth of the graph.
size_t shape_node_count(const Shape& s);

}  // namespace sdfray
