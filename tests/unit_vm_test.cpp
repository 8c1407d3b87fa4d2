// .vm import: prospero.vm (shared/bench-models) checked against an independent interpreter
// written here, in double precision; and a few hand-made .vm texts.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "sdfray/eval/point.hpp"
#include "sdfray/scene/scene.hpp"
#include "sdfray/scene/vm_import.hpp"

namespace {

using namespace sdfray;

const std::string kProspero = SDFRAY_SHARED_DIR "/bench-models/prospero.vm";

// The independent interpreter: `_id op args...` per line, `#` comments, the last clause the
// output. Parsed once into a flat program, evaluated in double.
struct VmProgram {
  enum Kind { Const, X, Y, Z, Add, Sub, Mul, Div, Max, Min, Neg, Square, Sqrt, Exp, Ln, Sin, Cos, Abs };
  struct Clause {
    Kind kind;
    int a = 0, b = 0;
    double value = 0;
  };
  std::vector<Clause> code;
  std::string error;

  static VmProgram parse(std::istream& in) {
    static const std::map<std::string, std::pair<Kind, int>> ops = {
        {"const", {Const, 0}}, {"var-x", {X, 0}},    {"var-y", {Y, 0}},   {"var-z", {Z, 0}},
        {"add", {Add, 2}},     {"sub", {Sub, 2}},    {"mul", {Mul, 2}},   {"div", {Div, 2}},
        {"max", {Max, 2}},     {"min", {Min, 2}},    {"neg", {Neg, 1}},   {"square", {Square, 1}},
        {"sqrt", {Sqrt, 1}},   {"exp", {Exp, 1}},    {"ln", {Ln, 1}},     {"sin", {Sin, 1}},
        {"cos", {Cos, 1}},     {"abs", {Abs, 1}}};
    VmProgram p;
    std::map<std::string, int> ids;
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
      ++line_no;
      if (auto h = line.find('#'); h != std::string::npos) line.resize(h);
      std::istringstream words(line);
      std::string id, op;
      if (!(words >> id)) continue;
      words >> op;
      auto it = ops.find(op);
      if (it == ops.end()) {
        p.error = "line " + std::to_string(line_no) + ": unknown op `" + op + "`";
        return p;
      }
      Clause c{it->second.first};
      if (c.kind == Const) {
        words >> c.value;
      } else {
        std::string arg;
        for (int k = 0; k < it->second.second; ++k) {
          words >> arg;
          auto a = ids.find(arg);
          if (a == ids.end()) {
            p.error = "line " + std::to_string(line_no) + ": undefined `" + arg + "`";
            return p;
          }
          (k == 0 ? c.a : c.b) = a->second;
        }
      }
      ids[id] = static_cast<int>(p.code.size());
      p.code.push_back(c);
    }
    if (p.code.empty()) p.error = "no clauses";
    return p;
  }

  double eval(double x, double y, double z, std::vector<double>& v) const {
    v.resize(code.size());
    for (size_t i = 0; i < code.size(); ++i) {
      const Clause& c = code[i];
      const double a = v[c.a], b = v[c.b];
      double r = 0;
      switch (c.kind) {
        case Const: r = c.value; break;
        case X: r = x; break;
        case Y: r = y; break;
        case Z: r = z; break;
        case Add: r = a + b; break;
        case Sub: r = a - b; break;
        case Mul: r = a * b; break;
        case Div: r = a / b; break;
        case Max: r = std::max(a, b); break;
        case Min: r = std::min(a, b); break;
        case Neg: r = -a; break;
        case Square: r = a * a; break;
        case Sqrt: r = std::sqrt(a); break;
        case Exp: r = std::exp(a); break;
        case Ln: r = std::log(a); break;
        case Sin: r = std::sin(a); break;
        case Cos: r = std::cos(a); break;
        case Abs: r = std::fabs(a); break;
      }
      v[i] = r;
    }
    return v.back();
  }
};

TEST(UnitVm, ProsperoSignMatchesIndependentInterpreter) {
  std::ifstream file(kProspero);
  ASSERT_TRUE(file.good()) << "the benchmark model is missing: " << kProspero
                           << " (expected in shared/bench-models; this test must not be skipped)";
  VmProgram ref = VmProgram::parse(file);
  ASSERT_TRUE(ref.error.empty()) << kProspero << ": " << ref.error;
  EXPECT_GT(ref.code.size(), 7000u);

  LoadResult r = load_vm_file(kProspero);
  ASSERT_TRUE(r.scene) << kProspero << ": " << (r.error ? r.error->format() : "?");
  ASSERT_TRUE(r.scene->imported);
  EXPECT_EQ(r.scene->dim, 2);  // prospero uses only x and y
  EXPECT_EQ(r.scene->render.style, Style2D::Sign);
  const Tape tape = compile(*r.scene);
  EXPECT_LE(tape.size(), ref.code.size());  // folded and deduplicated, never grown
  PointEvaluator pe(tape);

  std::mt19937_64 rng(0x9A05FE40);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int compared = 0, mismatches = 0, inside = 0;
  double worst = 0;
  std::vector<double> slots;
  for (int i = 0; i < 1000; ++i) {
    const double x = u(rng), y = u(rng);
    const double fd = ref.eval(x, y, 0, slots);
    const float ff = pe.eval(static_cast<float>(x), static_cast<float>(y), 0.f);
    if (std::fabs(fd) < 1e-4) continue;
    ++compared;
    inside += fd < 0;
    worst = std::max(worst, std::fabs(ff - fd));
    if ((fd < 0) != (ff < 0) && mismatches++ < 5)
      ADD_FAILURE() << "sign differs at (" << x << ", " << y << "): double " << fd << ", sdfray "
                    << ff;
  }
  EXPECT_EQ(mismatches, 0);
  EXPECT_GE(compared, 950);
  // The text covers a fair part of the square: both signs occur.
  EXPECT_GT(inside, 10);
  EXPECT_LT(inside, compared - 10);
  EXPECT_LT(worst, 1e-3) << "largest |float - double| difference";
}

TEST(UnitVm, HandWrittenCircle) {
  const std::string text =
      "# a unit circle\n"
      "_0 var-x\n_1 var-y\n_2 square _0\n_3 square _1\n_4 add _2 _3\n_5 sqrt _4\n"
      "_6 const 1\n_7 sub _5 _6\n";
  LoadResult r = load_vm_text("<circle.vm>", text);
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  EXPECT_EQ(r.scene->dim, 2);
  const Tape t = compile(*r.scene);
  PointEvaluator pe(t);
  EXPECT_FLOAT_EQ(pe.eval(3, 4, 0), 4.f);
  EXPECT_FLOAT_EQ(pe.eval(0, 0, 7), -1.f);
  std::istringstream in(text);
  VmProgram ref = VmProgram::parse(in);
  std::vector<double> slots;
  EXPECT_DOUBLE_EQ(ref.eval(3, 4, 0, slots), 4.0);
}

TEST(UnitVm, EveryVmOperation) {
  // One clause of each operation the format has, against the double interpreter.
  const std::string text =
      "_x var-x\n_y var-y\n_z var-z\n_c const 0.5\n"
      "_a add _x _y\n_s sub _a _z\n_m mul _s _c\n_d div _m _y\n_mx max _d _x\n_mn min _mx _c\n"
      "_n neg _mn\n_q square _n\n_r sqrt _q\n_e exp _r\n_l ln _e\n_si sin _l\n_co cos _si\n"
      "_ab abs _co\n_out add _ab _d\n";
  LoadResult r = load_vm_text("<ops.vm>", text);
  ASSERT_TRUE(r.scene) << (r.error ? r.error->format() : "?");
  EXPECT_EQ(r.scene->dim, 3);
  const Tape t = compile(*r.scene);
  PointEvaluator pe(t);
  std::istringstream in(text);
  VmProgram ref = VmProgram::parse(in);
  ASSERT_TRUE(ref.error.empty()) << ref.error;
  std::vector<double> slots;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.2f, 2.f);
  for (int i = 0; i < 100; ++i) {
    const float x = u(rng), y = u(rng), z = u(rng);
    const double want = ref.eval(x, y, z, slots);
    EXPECT_NEAR(pe.eval(x, y, z), want, 1e-5 * std::max(1.0, std::fabs(want))) << x << " " << y << " " << z;
  }
}

// sdfray's fused instructions (which `dump --tape` prints) are not operations of the format.
TEST(UnitVm, FusedInstructionsAreNotVmOperations) {
  for (const char* clause : {"_1 dist3", "_1 add-imm _0", "_1 length3 _0 _0 _0"}) {
    LoadResult r = load_vm_text("t.vm", std::string("_0 var-x\n") + clause + "\n");
    EXPECT_FALSE(r.scene) << clause;
    ASSERT_TRUE(r.error) << clause;
    const std::string op = std::string(clause).substr(3, std::string(clause).find(' ', 3) - 3);
    EXPECT_NE(r.error->format().find("t.vm:2:4: error: unknown operation `" + op + "`"), std::string::npos)
        << r.error->format();
  }
}

TEST(UnitVm, MissingFileIsAnError) {
  LoadResult r = load_vm_file("/nonexistent/dir/none.vm");
  EXPECT_FALSE(r.scene);
  ASSERT_TRUE(r.error);
  EXPECT_EQ(r.error->exit_code, kExitNoInput);
}

}  // namespace
