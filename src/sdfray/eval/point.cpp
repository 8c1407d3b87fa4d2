#include "sdfray/eval/point.hpp"

#include "sdfray/eval/run.hpp"

namespace sdfray {

float PointEvaluator::eval(vec3 p) {
  const float point[3] = {p.x, p.y, p.z};
  return run_tape<float>(*tape_, point, slots_);
}

float PointEvaluator::eval_material(vec3 p, MaterialSample* material) {
  const float d = eval(p);
  const auto& code = tape_->code;
  mats_.assign(code.size(), MaterialSample{});
  const float* v = slots_.data();
  for (size_t i = 0; i < code.size(); ++i) {
    const Instr& in = code[i];
    const OpInfo& info = op_info(in.op);
    MaterialSample& m = mats_[i];
    switch (info.material) {
      case MaterialRule::Tag:
        // A tag names the whole subtree: a blend inside it is of one material.
        m = MaterialSample{static_cast<int>(in.imm), 0, 0.f};
        break;
      case MaterialRule::Pick:
        // min picks the smaller, max the larger; ties go to the first argument.
        m = (in.op == Op::Min ? v[in.b] < v[in.a] : v[in.b] > v[in.a]) ? mats_[in.b] : mats_[in.a];
        break;
      case MaterialRule::Choose:
        m = v[in.a] != 0.f ? mats_[in.b] : mats_[in.c];
        break;
      case MaterialRule::Blend: {
        const float a = v[in.a], b = v[in.b], k = v[in.c];
        const bool a_wins = !(b < a);
        m = a_wins ? mats_[in.a] : mats_[in.b];
        const MaterialSample& loser = a_wins ? mats_[in.b] : mats_[in.a];
        const float h = k > 0.f ? max(k - abs(a - b), 0.f) / k : 0.f;
        if (h > 0.f && loser.id != m.id) {
          m.other = loser.id;
          m.weight = 0.5f * h;
        }
        break;
      }
      case MaterialRule::First: {
        const int arity = info.arity;
        if (arity >= 1 && mats_[in.a].id) m = mats_[in.a];
        else if (arity >= 2 && mats_[in.b].id) m = mats_[in.b];
        else if (arity >= 3 && mats_[in.c].id) m = mats_[in.c];
        break;
      }
    }
  }
  if (material) *material = mats_.back();
  return d;
}

}  // namespace sdfray
