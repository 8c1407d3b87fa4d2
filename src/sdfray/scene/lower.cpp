// Lowering: Shape graph -> Tape. The graph is evaluated over Sym, so every formula records its
// instructions into one TapeBuilder, which folds and merges them; finish() drops dead code.
#include "sdfray/ir/builder.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/util/bigstack.hpp"

namespace sdfray {

Tape lower(const Shape& shape) {
  // The walk recurses once per level of the graph (the language allows 4096): give it a stack
  // that holds that depth in every build.
  Tape tape;
  run_with_big_stack([&] {
    TapeBuilder b;
    vec<3, Sym> p{Sym(&b, b.var(0)), Sym(&b, b.var(1)), Sym(&b, b.var(2))};
    Sym d = eval_shape<Sym>(shape, p);
    uint32_t out = d.is_const() ? b.constant(d.c) : d.id;
    tape = b.finish(out, shape.dim);
  });
  return tape;
}

Tape compile(const Scene& scene) {
  if (scene.imported) return *scene.imported;
  return lower(*scene.shape);
}

}  // namespace sdfray
