#include "sdfray/scene/shape.hpp"

#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

namespace sdfray {

Shape::~Shape() {
  std::vector<ShapePtr> pending = std::move(children);
  while (!pending.empty()) {
    ShapePtr s = std::move(pending.back());
    pending.pop_back();
    // (Held by nothing else: its children are taken before it goes, so it goes childless. It
    // was made as a Shape, not a const one: only the pointers to it are const.)
    if (s && s.use_count() == 1) {
      auto& kids = const_cast<Shape&>(*s).children;
      for (ShapePtr& k : kids) pending.push_back(std::move(k));
      kids.clear();
    }
  }
}

std::string_view node_kind_name(NodeKind kind) {
  switch (kind) {
    case NodeKind::Primitive: return "primitive";
    case NodeKind::Union: return "union";
    case NodeKind::Intersection: return "intersection";
    case NodeKind::Difference: return "difference";
    case NodeKind::Xor: return "xor";
    case NodeKind::SmoothUnion: return "smooth_union";
    case NodeKind::SmoothIntersection: return "smooth_intersection";
    case NodeKind::SmoothDifference: return "smooth_difference";
    case NodeKind::Translate: return "translate";
    case NodeKind::Transform: return "rotate";
    case NodeKind::Scale: return "scale";
    case NodeKind::ScaleAxes: return "scale";
    case NodeKind::Affine: return "affine";
    case NodeKind::Mirror: return "mirror";
    case NodeKind::Reflect: return "reflect";
    case NodeKind::Twist: return "twist";
    case NodeKind::Bend: return "bend";
    case NodeKind::Round: return "round";
    case NodeKind::Onion: return "onion";
    case NodeKind::Elongate: return "elongate";
    case NodeKind::Repeat: return "repeat";
    case NodeKind::RepeatLimited: return "repeat";
    case NodeKind::RepeatPolar: return "repeat_polar";
    case NodeKind::Extrude: return "extrude";
    case NodeKind::Revolve: return "revolve";
    case NodeKind::Material: return "material";
    case NodeKind::Field: return "field";
    case NodeKind::Warp: return "warp";
    case NodeKind::Displace: return "displace";
  }
  return "?";
}

float twist_lipschitz(float k, float r) {
  if (!std::isfinite(r)) return kUnknownLipschitz;
  const float a = std::fabs(k) * r;
  return 0.5f * (a + std::sqrt(a * a + 4.f));
}

namespace {

float max_child_lipschitz(const std::vector<ShapePtr>& children) {
  float l = 0.f;
  for (const ShapePtr& c : children) {
    if (c->lipschitz < 0.f) return kUnknownLipschitz;
    l = std::max(l, c->lipschitz);
  }
  return l;
}

}  // namespace

ShapePtr make_primitive(const PrimitiveDef* def, std::vector<float> params, SourceLoc loc) {
  auto s = std::make_shared<Shape>();
  s->kind = NodeKind::Primitive;
  s->dim = def->dim;
  s->prim = def;
  s->params = std::move(params);
  s->lipschitz = def->lipschitz;
  s->exact = def->exact;
  s->loc = loc;
  if (def->bounds) s->bounds = def->bounds(s->params.data());
  if (def->dim == 2) s->bounds.lo.z = s->bounds.hi.z = 0.f;
  return s;
}

namespace {

// Shape::blend of a node from its children's (see node_bounds' smooth union).
float node_blend(NodeKind kind, const std::vector<ShapePtr>& ch, const std::vector<float>& a) {
  if (ch.empty()) return 0.f;
  float p = 0.f;
  int blended = 0;
  for (const ShapePtr& s : ch) {
    if (s->blend < 0.f) return -1.f;
    if (s->blend > 0.f) ++blended, p = std::max(p, s->blend);
  }
  switch (kind) {
    case NodeKind::Union:        // min: no lower than its least child
    case NodeKind::Translate:    // moved, not deformed
    case NodeKind::Material:
      return p;
    case NodeKind::SmoothUnion: {
      const float k = a[0];
      if (!(k >= 0.f)) return -1.f;
      if (blended == 0) return k * 0.25f;
      if (blended == 1) return std::max(p, k);
      return p + k * 0.25f;
    }
    default:
      return -1.f;  // not followed through other nodes (their boxes are their own)
  }
}

// The bounds of a node from its children's (conservative: may be larger than the shape).
Bounds node_bounds(NodeKind kind, const std::vector<ShapePtr>& ch, const std::vector<float>& a, int dim) {
  auto flat = [&](Bounds b) {
    if (dim == 2) b.lo.z = b.hi.z = 0.f;
    return b;
  };
  if (ch.empty()) return Bounds::everywhere();
  const Bounds& c = ch[0]->bounds;
  switch (kind) {
    case NodeKind::Union:
    case NodeKind::Xor: {
      Bounds b = c;
      for (const ShapePtr& s : ch) b = b.hull(s->bounds);
      return b;
    }
    case NodeKind::SmoothUnion: {
      // One child already blended by P > 0, the others exact: the value lies at most
      // max(P, k) under the least primitive's, so the children's boxes (the others widened by
      // P too) are widened by what k adds to P. Otherwise each blend adds k / 4.
      const float k = a[0];
      int blended = 0;
      float p = 0.f;
      bool known = true;
      for (const ShapePtr& s : ch) {
        if (s->blend < 0.f) known = false;
        if (s->blend > 0.f) ++blended, p = std::max(p, s->blend);
      }
      Bounds b = c;
      if (known && blended == 1 && k >= 0.f) {
        b = Bounds::box(vec3(Bounds::kInf), vec3(-Bounds::kInf));
        for (const ShapePtr& s : ch) b = b.hull(s->blend > 0.f ? s->bounds : s->bounds.expanded(p));
        return flat(b.expanded(std::max(k - p, 0.f)));
      }
      for (const ShapePtr& s : ch) b = b.hull(s->bounds);
      return flat(b.expanded(k * 0.25f));
    }
    case NodeKind::Intersection:
    case NodeKind::SmoothIntersection: {
      Bounds b = c;
      for (const ShapePtr& s : ch) b = b.intersect(s->bounds);
      return b;
    }
    case NodeKind::Difference:
    case NodeKind::SmoothDifference:
    case NodeKind::Material:
      return c;
    case NodeKind::Translate:
      return {c.lo + vec3{a[0], a[1], a[2]}, c.hi + vec3{a[0], a[1], a[2]}};
    case NodeKind::Transform:
    case NodeKind::Reflect:
    case NodeKind::Mirror: {
      if (!c.finite()) return Bounds::everywhere();
      // World points of the object's corners: p = M^T q (rotation), or the reflections.
      Bounds b{vec3(Bounds::kInf), vec3(-Bounds::kInf)};
      for (int i = 0; i < 8; ++i) {
        vec3 q = c.corner(i), p;
        if (kind == NodeKind::Transform) {
          p = {a[0] * q.x + a[3] * q.y + a[6] * q.z, a[1] * q.x + a[4] * q.y + a[7] * q.z,
               a[2] * q.x + a[5] * q.y + a[8] * q.z};
        } else {
          vec3 n{a[0], a[1], a[2]};
          float h = kind == NodeKind::Reflect ? a[3] : 0.f;
          p = q - n * (2.f * (dot(q, n) + h));
          if (kind == NodeKind::Mirror) b = b.hull({q, q});
        }
        b = b.hull({p, p});
      }
      return flat(b);
    }
    case NodeKind::Affine: {
      if (!c.finite()) return Bounds::everywhere();
      // World points of the local box's corners: p = A^-1 (q - t), by the adjugate.
      const double m[9] = {a[0], a[1], a[2], a[4], a[5], a[6], a[8], a[9], a[10]};
      double inv[9] = {m[4] * m[8] - m[5] * m[7], m[2] * m[7] - m[1] * m[8], m[1] * m[5] - m[2] * m[4],
                       m[5] * m[6] - m[3] * m[8], m[0] * m[8] - m[2] * m[6], m[2] * m[3] - m[0] * m[5],
                       m[3] * m[7] - m[4] * m[6], m[1] * m[6] - m[0] * m[7], m[0] * m[4] - m[1] * m[3]};
      const double det = m[0] * inv[0] + m[1] * inv[3] + m[2] * inv[6];
      if (det == 0.0) return Bounds::everywhere();
      Bounds b{vec3(Bounds::kInf), vec3(-Bounds::kInf)};
      for (int i = 0; i < 8; ++i) {
        vec3 q = c.corner(i);
        const double d[3] = {q.x - a[3], q.y - a[7], q.z - a[11]};
        vec3 p;
        for (int r = 0; r < 3; ++r)
          p[r] = static_cast<float>((inv[3 * r] * d[0] + inv[3 * r + 1] * d[1] + inv[3 * r + 2] * d[2]) / det);
        b = b.hull({p, p});
      }
      // float rounding of the map: widen by a hair so the shape stays inside.
      return flat(b.expanded(1e-5f * (1.f + std::max(length(b.lo), length(b.hi)))));
    }
    case NodeKind::Scale:
      return {c.lo * a[0], c.hi * a[0]};
    case NodeKind::ScaleAxes:
      return {c.lo * vec3{a[0], a[1], a[2]}, c.hi * vec3{a[0], a[1], a[2]}};
    case NodeKind::Twist: {
      float r = c.radius_about_y();
      return {{-r, c.lo.y, -r}, {r, c.hi.y, r}};
    }
    case NodeKind::Bend: {
      float r = c.radius_about_z();
      return {{-r, -r, c.lo.z}, {r, r, c.hi.z}};
    }
    case NodeKind::Round:
    case NodeKind::Onion:
      return flat(c.expanded(a[0]));
    case NodeKind::Elongate:
      return flat({c.lo - vec3{a[0], a[1], a[2]}, c.hi + vec3{a[0], a[1], a[2]}});
    case NodeKind::Repeat: {
      Bounds b = c;
      for (int i = 0; i < 3; ++i)
        if (a[i] > 0.f) b.lo[i] = -Bounds::kInf, b.hi[i] = Bounds::kInf;
      return b;
    }
    case NodeKind::RepeatLimited: {
      Bounds b = c;
      for (int i = 0; i < 3; ++i)
        if (a[i] > 0.f) b.lo[i] -= a[i] * a[3 + i], b.hi[i] += a[i] * a[3 + i];
      return b;
    }
    case NodeKind::RepeatPolar: {
      if (dim == 2) {
        float r = c.radius_about_z();
        return flat({{-r, -r, 0}, {r, r, 0}});
      }
      float r = c.radius_about_y();
      return {{-r, c.lo.y, -r}, {r, c.hi.y, r}};
    }
    case NodeKind::Extrude:
      return {{c.lo.x, c.lo.y, -a[0]}, {c.hi.x, c.hi.y, a[0]}};
    case NodeKind::Revolve: {
      float r = a[0] + std::max(std::fabs(c.lo.x), std::fabs(c.hi.x));
      return {{-r, c.lo.y, -r}, {r, c.hi.y, r}};
    }
    case NodeKind::Primitive:
    case NodeKind::Field:
    case NodeKind::Warp:
    case NodeKind::Displace:
      return Bounds::everywhere();
  }
  return Bounds::everywhere();
}

}  // namespace

ShapePtr make_node(NodeKind kind, std::vector<ShapePtr> children, std::vector<float> params,
                   SourceLoc loc) {
  auto s = std::make_shared<Shape>();
  s->kind = kind;
  s->params = std::move(params);
  s->loc = loc;
  s->dim = children.empty() ? 3 : children[0]->dim;
  const float lc = max_child_lipschitz(children);
  const bool child_exact = !children.empty() && children[0]->exact;
  s->lipschitz = lc;
  s->exact = false;
  switch (kind) {
    case NodeKind::Translate:
    case NodeKind::Transform:
    case NodeKind::Reflect:
    case NodeKind::Scale:
    case NodeKind::Round:
    case NodeKind::Onion:
    case NodeKind::Material:
      s->exact = child_exact;
      break;
    case NodeKind::Revolve:
      s->dim = 3;
      s->exact = child_exact;
      break;
    case NodeKind::Extrude:
      // The box formula of (d, |z| - h) is 1-Lipschitz in those two, whose Jacobian rows are
      // orthogonal: the bound is max(L, 1).
      s->dim = 3;
      s->exact = child_exact;
      if (lc >= 0.f) s->lipschitz = std::max(lc, 1.f);
      break;
    case NodeKind::Elongate:
      // The exact form's two terms never vary together: in the core only the depth (slope 1),
      // outside it only the child's field.
      if (s->params.size() > 3 && s->params[3] == float(ElongateForm::Exact) && lc >= 0.f)
        s->lipschitz = std::max(lc, 1.f);
      break;
    case NodeKind::ScaleAxes:
      // f(p / s) * min(s): its gradient is grad f scaled per axis by min(s) / s_i <= 1, so the
      // child's bound holds; the field is a bound (it under-estimates along the longer axes).
      break;
    case NodeKind::Twist:
    case NodeKind::Bend: {
      const Bounds& b = children[0]->bounds;
      float f = twist_lipschitz(s->params[0],
                                kAxisMargin * (kind == NodeKind::Twist ? b.radius_about_y() : b.radius_about_z()));
      s->lipschitz = (lc < 0.f || f < 0.f) ? kUnknownLipschitz : lc * f;
      break;
    }
    default:
      break;
  }
  s->bounds = node_bounds(kind, children, s->params, s->dim);
  s->blend = node_blend(kind, children, s->params);
  s->children = std::move(children);
  return s;
}

ShapePtr make_material(ShapePtr child, int material, SourceLoc loc) {
  auto s = std::const_pointer_cast<Shape>(make_node(NodeKind::Material, {std::move(child)}, {}, loc));
  s->material = material;
  return s;
}

void singular_values3(const double a[9], double out[3]) {
  // Eigenvalues of the symmetric A^T A by cyclic Jacobi rotations; their roots are A's
  // singular values.
  double s[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) s[i][j] = a[i] * a[j] + a[3 + i] * a[3 + j] + a[6 + i] * a[6 + j];
  for (int sweep = 0; sweep < 50; ++sweep) {
    double off = s[0][1] * s[0][1] + s[0][2] * s[0][2] + s[1][2] * s[1][2];
    if (off < 1e-30 * (s[0][0] * s[0][0] + s[1][1] * s[1][1] + s[2][2] * s[2][2]) || off == 0.0) break;
    for (int p = 0; p < 2; ++p) {
      for (int q = p + 1; q < 3; ++q) {
        if (s[p][q] == 0.0) continue;
        const double theta = (s[q][q] - s[p][p]) / (2.0 * s[p][q]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), sn = t * c;
        for (int k = 0; k < 3; ++k) {  // S <- S J
          const double kp = s[k][p], kq = s[k][q];
          s[k][p] = c * kp - sn * kq;
          s[k][q] = sn * kp + c * kq;
        }
        for (int k = 0; k < 3; ++k) {  // S <- J^T S
          const double pk = s[p][k], qk = s[q][k];
          s[p][k] = c * pk - sn * qk;
          s[q][k] = sn * pk + c * qk;
        }
      }
    }
  }
  double e[3] = {s[0][0], s[1][1], s[2][2]};
  std::sort(e, e + 3, [](double x, double y) { return x > y; });
  for (int i = 0; i < 3; ++i) out[i] = std::sqrt(std::max(e[i], 0.0));
}

ShapePtr make_affine(ShapePtr child, const float m[12], SourceLoc loc) {
  const double a[9] = {m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]};
  double sv[3];
  singular_values3(a, sv);
  if (!(sv[2] > 1e-12 * std::max(sv[0], 1.0))) return nullptr;
  const bool rigid = std::fabs(sv[0] - 1.0) < 1e-6 && std::fabs(sv[2] - 1.0) < 1e-6;
  std::vector<float> params(m, m + 12);
  params.push_back(rigid ? 1.f : static_cast<float>(1.0 / sv[0]));
  const bool child_exact = child->exact;
  auto s = std::const_pointer_cast<Shape>(make_node(NodeKind::Affine, {std::move(child)}, std::move(params), loc));
  s->exact = child_exact && rigid;
  return s;
}

ShapePtr make_field(int dim, ExprPtr e, float lipschitz, bool declared, SourceLoc loc) {
  auto s = std::make_shared<Shape>();
  s->kind = NodeKind::Field;
  s->dim = dim;
  s->expr[0] = std::move(e);
  s->lipschitz = declared ? lipschitz : kUnknownLipschitz;
  s->exact = false;
  s->loc = loc;
  return s;
}

ShapePtr make_warp(ShapePtr child, ExprPtr x, ExprPtr y, ExprPtr z, float lipschitz,
                   SourceLoc loc) {
  auto s = std::const_pointer_cast<Shape>(make_node(NodeKind::Warp, {std::move(child)}, {}, loc));
  s->expr[0] = std::move(x);
  s->expr[1] = std::move(y);
  s->expr[2] = std::move(z);
  s->lipschitz = lipschitz;
  return s;
}

ShapePtr make_displace(ShapePtr child, ExprPtr e, float lipschitz, SourceLoc loc) {
  auto s =
      std::const_pointer_cast<Shape>(make_node(NodeKind::Displace, {std::move(child)}, {}, loc));
  s->expr[0] = std::move(e);
  s->lipschitz = lipschitz;
  return s;
}

namespace {

template <class T>
T tag_material(const T& v, int, const vec<3, T>&) {
  return v;
}
template <>
Sym tag_material<Sym>(const Sym& v, int id, const vec<3, Sym>& p) {
  if (!v.is_const()) return sym_op(Op::Material, v, Sym(), Sym(), static_cast<float>(id));
  // A constant field still names its material: tag it in the tape the point lives in.
  TapeBuilder* b = p.x.b ? p.x.b : (p.y.b ? p.y.b : p.z.b);
  if (!b) return v;
  return Sym(b, b->emit(Op::Material, b->constant(v.c), 0, 0, static_cast<float>(id)));
}

// Evaluates a lambda's expression DAG at p, each shared subexpression once.
template <class T>
struct ExprEval {
  const vec<3, T>& p;
  std::unordered_map<const Expr*, T> memo;
  T operator()(const Expr* e) {
    if (!e) return T(0.f);
    auto it = memo.find(e);
    if (it != memo.end()) return it->second;
    const int arity = op_info(e->op).arity;
    T a = arity >= 1 ? (*this)(e->a.get()) : T(0.f);
    T b = arity >= 2 ? (*this)(e->b.get()) : T(0.f);
    T c = arity >= 3 ? (*this)(e->c.get()) : T(0.f);
    const T point[3] = {p.x, p.y, p.z};
    T r = apply_op<T>(e->op, a, b, c, e->imm, point);
    memo.emplace(e, r);
    return r;
  }
};

SmoothKernel kernel_of(const Shape& s) {
  return s.params.size() > 1 ? static_cast<SmoothKernel>(static_cast<int>(s.params[1]))
                             : SmoothKernel::Poly;
}

template <class T>
vec<3, T> v3(const float* a) {
  return {T(a[0]), T(a[1]), T(a[2])};
}

// Rounds to the nearest integer, halves away from... up (floor(x + 0.5)), as GLSL's round
// is implementation-defined at halves.
template <class T>
T round_half_up(const T& x) {
  return floor(x + T(0.5f));
}

}  // namespace

template <class T>
T smooth_min_kernel(const T& a, const T& b, float k, SmoothKernel kernel) {
  T poly = smooth_min(a, b, T(k));
  if (kernel == SmoothKernel::Poly || !(k > 0.f)) return poly;
  T m = min(a, b), x = abs(a - b), v;
  if (kernel == SmoothKernel::Exp) {
    // -w ln(e^(-a/w) + e^(-b/w)) = min(a, b) - w ln(1 + e^(-|a - b|/w)), w = k / (4 ln 2).
    const float w = k / (4.f * 0.69314718f);
    v = m - T(w) * log(T(1.f) + exp(x * T(-1.f / w)));
  } else {
    // (a + b - sqrt((a - b)^2 + w^2)) / 2 = min(a, b) + (|a - b| - sqrt((a - b)^2 + w^2)) / 2,
    // w = k / 2.
    const float w = 0.5f * k;
    v = m + (x - sqrt(x * x + T(w * w))) * T(0.5f);
  }
  // The value is v; the polynomial blend carries the material weights.
  return poly + (v - poly);
}

template float smooth_min_kernel<float>(const float&, const float&, float, SmoothKernel);
template Dual smooth_min_kernel<Dual>(const Dual&, const Dual&, float, SmoothKernel);
template Sym smooth_min_kernel<Sym>(const Sym&, const Sym&, float, SmoothKernel);

namespace {

// One node over already-evaluated children (eval_shape recurses through `sub`).
template <class T>
T eval_node(const Shape& s, const vec<3, T>& p) {
  const float* a = s.params.data();
  const auto& ch = s.children;
  const T zero(0.f);
  auto sub = [&](const Shape& c, const vec<3, T>& q) { return eval_shape(c, q); };
  switch (s.kind) {
    case NodeKind::Primitive:
      return s.prim->eval<T>(p, a);
    case NodeKind::Union: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i) d = min(d, sub(*ch[i], p));
      return d;
    }
    case NodeKind::Intersection: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i) d = max(d, sub(*ch[i], p));
      return d;
    }
    case NodeKind::Difference: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i) d = max(d, -sub(*ch[i], p));
      return d;
    }
    case NodeKind::Xor: {
      T f = sub(*ch[0], p), g = sub(*ch[1], p);
      return max(min(f, g), -max(f, g));
    }
    case NodeKind::SmoothUnion: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i)
        d = smooth_min_kernel(d, sub(*ch[i], p), a[0], kernel_of(s));
      return d;
    }
    case NodeKind::SmoothIntersection: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i)
        d = -smooth_min_kernel(-d, -sub(*ch[i], p), a[0], kernel_of(s));
      return d;
    }
    case NodeKind::SmoothDifference: {
      T d = sub(*ch[0], p);
      for (size_t i = 1; i < ch.size(); ++i)
        d = -smooth_min_kernel(-d, sub(*ch[i], p), a[0], kernel_of(s));
      return d;
    }
    case NodeKind::Translate:
      return sub(*ch[0], p - v3<T>(a));
    case NodeKind::Transform: {
      vec<3, T> q{T(a[0]) * p.x + T(a[1]) * p.y + T(a[2]) * p.z,
                  T(a[3]) * p.x + T(a[4]) * p.y + T(a[5]) * p.z,
                  T(a[6]) * p.x + T(a[7]) * p.y + T(a[8]) * p.z};
      return sub(*ch[0], q);
    }
    case NodeKind::Affine: {
      vec<3, T> q{T(a[0]) * p.x + T(a[1]) * p.y + T(a[2]) * p.z + T(a[3]),
                  T(a[4]) * p.x + T(a[5]) * p.y + T(a[6]) * p.z + T(a[7]),
                  T(a[8]) * p.x + T(a[9]) * p.y + T(a[10]) * p.z + T(a[11])};
      T d = sub(*ch[0], q);
      return a[12] == 1.f ? d : d * T(a[12]);
    }
    case NodeKind::Scale:
      return sub(*ch[0], p * T(1.f / a[0])) * T(a[0]);
    case NodeKind::ScaleAxes: {
      vec<3, T> q{p.x * T(1.f / a[0]), p.y * T(1.f / a[1]), p.z * T(1.f / a[2])};
      float smin = s.dim == 2 ? std::min(a[0], a[1]) : std::min({a[0], a[1], a[2]});
      return sub(*ch[0], q) * T(smin);
    }
    case NodeKind::Mirror: {
      vec<3, T> n = v3<T>(a);
      return sub(*ch[0], p - n * (T(2.f) * min(dot(p, n), zero)));
    }
    case NodeKind::Reflect: {
      vec<3, T> n = v3<T>(a);
      return sub(*ch[0], p - n * (T(2.f) * (dot(p, n) + T(a[3]))));
    }
    case NodeKind::Twist: {
      // Turn the cross-section at height y by +k y: rotate the point by -k y about y.
      T ang = -T(a[0]) * p.y;
      T c = cos(ang), sn = sin(ang);
      vec<3, T> q{c * p.x + sn * p.z, p.y, -sn * p.x + c * p.z};
      return sub(*ch[0], q);
    }
    case NodeKind::Bend: {
      T ang = T(a[0]) * p.x;
      T c = cos(ang), sn = sin(ang);
      // opCheapBend: q.xy = mat2(c, -s, s, c) * p.xy in GLSL's column-major reading.
      vec<3, T> q{c * p.x + sn * p.y, -sn * p.x + c * p.y, p.z};
      return sub(*ch[0], q);
    }
    case NodeKind::Round:
      return sub(*ch[0], p) - T(a[0]);
    case NodeKind::Onion:
      return abs(sub(*ch[0], p)) - T(a[0]);
    case NodeKind::Elongate: {
      vec<3, T> h = v3<T>(a);
      vec<3, T> q = p - clamp(p, -h, h);
      if (s.params.size() < 4 || a[3] != float(ElongateForm::Exact)) return sub(*ch[0], q);
      // Within the core (every |p_i| < h_i) q is 0: add the (negative) depth into the core.
      vec<3, T> e = abs(p) - h;
      T depth = s.dim == 2 ? max(e.x, e.y) : max(e.x, max(e.y, e.z));
      return sub(*ch[0], q) + min(depth, zero);
    }
    case NodeKind::Repeat:
    case NodeKind::RepeatLimited: {
      const bool mirrored = s.kind == NodeKind::Repeat && s.params.size() > 3 && a[3] != 0.f;
      vec<3, T> q = p;
      for (int i = 0; i < 3; ++i) {
        if (a[i] == 0.f) continue;
        T cell = round_half_up(p[i] * T(1.f / a[i]));
        if (s.kind == NodeKind::RepeatLimited) cell = clamp(cell, T(-a[3 + i]), T(a[3 + i]));
        q[i] = p[i] - T(a[i]) * cell;
        // Odd cells see the child mirrored, so neighbours meet face to face.
        if (mirrored) q[i] = q[i] * (T(1.f) - T(2.f) * abs(mod(cell, T(2.f))));
      }
      return sub(*ch[0], q);
    }
    case NodeKind::RepeatPolar: {
      // About the z axis in 2D (the xy plane), about y in 3D (the xz plane).
      const float sector = kTau / a[0];
      const bool planar = s.dim == 2;
      T u = planar ? p.x : p.x, v = planar ? p.y : p.z;
      T r = sqrt(u * u + v * v);
      T ang = mod(atan2(v, u) + T(0.5f * sector), T(sector)) - T(0.5f * sector);
      T nu = r * cos(ang), nv = r * sin(ang);
      vec<3, T> q = planar ? vec<3, T>{nu, nv, p.z} : vec<3, T>{nu, p.y, nv};
      return sub(*ch[0], q);
    }
    case NodeKind::Extrude: {
      T d = sub(*ch[0], vec<3, T>{p.x, p.y, zero});
      vec<2, T> w{d, abs(p.z) - T(a[0])};
      return min(max(w.x, w.y), zero) + length(max(w, zero));
    }
    case NodeKind::Revolve: {
      vec<3, T> q{length(xz(p)) - T(a[0]), p.y, zero};
      return sub(*ch[0], q);
    }
    case NodeKind::Material:
      return tag_material(sub(*ch[0], p), s.material, p);
    case NodeKind::Field:
      return ExprEval<T>{p, {}}(s.expr[0].get());
    case NodeKind::Warp: {
      ExprEval<T> ev{p, {}};
      vec<3, T> q{ev(s.expr[0].get()), ev(s.expr[1].get()), s.expr[2] ? ev(s.expr[2].get()) : zero};
      return sub(*ch[0], q);
    }
    case NodeKind::Displace:
      return sub(*ch[0], p) + ExprEval<T>{p, {}}(s.expr[0].get());
  }
  return zero;
}

}  // namespace

template <class T>
T eval_shape(const Shape& s, const vec<3, T>& p) {
  return eval_node(s, p);
}

template float eval_shape<float>(const Shape&, const vec<3, float>&);
template Dual eval_shape<Dual>(const Shape&, const vec<3, Dual>&);
template Sym eval_shape<Sym>(const Shape&, const vec<3, Sym>&);

size_t shape_node_count(const Shape& root) {
  std::unordered_set<const Shape*> seen;
  std::vector<const Shape*> stack{&root};
  while (!stack.empty()) {
    const Shape* s = stack.back();
    stack.pop_back();
    if (!seen.insert(s).second) continue;
    for (const ShapePtr& c : s->children) stack.push_back(c.get());
  }
  return seen.size();
}

}  // namespace sdfray
