#include "sdfray/eval/trim.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sdfray/eval/batch.hpp"

namespace sdfray {

namespace {

// An affine form: the value at p = centre + y is k0 + g . y + something in [lo, hi], for every
// y within the box's half sides.
struct Form {
  double k0, g[3], lo, hi;
};

// The float rounding allowed for: of a distance |p + o| + r, and of the smooth minimum's float
// formula, 2^-20 of the magnitudes involved (sixteen times the unit 2^-24, against the few
// units each rounds by). The forms' own arithmetic is in double, far inside that.
constexpr double kRound = 0x1p-20;
constexpr double kTiny = 1e-30;  // (subnormal results)
// Distances and boxes are at most this far out (a float's square overflows near 1.8e19).
constexpr double kFar = 1e18;
// TrimWork::forms: a sphere's form in eight rows (value, gradient, error's ends, spread, radius).
constexpr size_t kFormRows = 8;

double spread(const Form& f, const double* e) {
  return std::fabs(f.g[0]) * e[0] + std::fabs(f.g[1]) * e[1] + std::fabs(f.g[2]) * e[2];
}

// With t = a - d: smooth_min(a, d) = d + phi(t) = a + phi(t) - t, where
// phi(t) = min(t, 0) - (k / 4) max(0, 1 - |t| / k)^2 is nondecreasing (its derivative is
// clamp((1 - t / k) / 2, 0, 1)) and phi(t) - t nonincreasing.
double phi(double t, double k) {
  const double h = std::max(0.0, 1.0 - std::fabs(t) / k);
  return std::min(t, 0.0) - 0.25 * k * h * h;
}

Form difference(const Form& a, const Form& b) {
  return Form{a.k0 - b.k0, {a.g[0] - b.g[0], a.g[1] - b.g[1], a.g[2] - b.g[2]}, a.lo - b.hi, a.hi - b.lo};
}

// The form of the float smooth_min(a, d, k) over the box, from the forms of its arguments
// (spreads sa and sd), t = a - d (spread st) and t's range [tl, th], where |t| < k somewhere
// (elsewhere the formula gives the smaller side exactly), widened by the formula's rounding
// `round`; its spread into *sp. The narrowest of
// three: d + phi(t), a + phi(t) - t, and (where |t| < k throughout) the blend's quadratic
// (a + d) / 2 - k / 4 - t^2 / (4 k) taken about t's centre value.
Form smooth_form(const Form& a, double sa, const Form& d, double sd, const Form& t, double st, double tl,
                 double th, double k, const double* e, double round, double* sp) {
  const double pl = phi(tl, k), ph = phi(th, k);
  const double width_d = (d.hi + ph) - (d.lo + pl), width_a = (a.hi + pl - tl) - (a.lo + ph - th);
  Form best;
  double width;
  if (width_a < width_d) {
    best = a, *sp = sa, width = width_a;
    best.lo += ph - th;
    best.hi += pl - tl;
  } else {
    best = d, *sp = sd, width = width_d;
    best.lo += pl;
    best.hi += ph;
  }
  if (tl > -k && th < k) {
    const double tau = t.k0, s = tau / (2.0 * k);
    const double w = st + std::max(std::fabs(t.lo), std::fabs(t.hi));
    const double lo = 0.5 * (a.lo + d.lo) - std::max(s * t.lo, s * t.hi) - w * w / (4.0 * k);
    const double hi = 0.5 * (a.hi + d.hi) - std::min(s * t.lo, s * t.hi);
    if (hi - lo < width) {
      best.k0 = 0.5 * (a.k0 + d.k0) - 0.25 * k - tau * tau / (4.0 * k);
      for (int i = 0; i < 3; ++i) best.g[i] = 0.5 * (a.g[i] + d.g[i]) - s * t.g[i];
      best.lo = lo;
      best.hi = hi;
      *sp = spread(best, e);
    }
  }
  best.lo -= round;
  best.hi += round;
  return best;
}

}  // namespace

bool trim_chain(const Tape& tape, const Interval box[3], TrimWork& w, Tape* out) {
  // (A chain of smooth unions ends in one, or in one and its cap: other tapes are passed over
  // without a walk.)
  const size_t n = tape.code.size();
  if (!(n >= 3 && (tape.code[n - 1].op == Op::SmoothMin || (n >= 5 && tape.code[n - 3].op == Op::SmoothMin))))
    return false;
  w.dist3.clear();
  const SphereChain c = sphere_chain(tape, &w.dist3);
  if (c.join != SphereChain::kSmooth || c.count < 2) return false;
  double ctr[3], e[3];
  for (int a = 0; a < 3; ++a) {
    if (box[a].maybe_nan || !std::isfinite(box[a].lo) || !std::isfinite(box[a].hi)) return false;
    ctr[a] = 0.5 * (double(box[a].lo) + box[a].hi);
    e[a] = 0.5 * (double(box[a].hi) - box[a].lo);
  }
  const auto& code = tape.code;
  const uint32_t m = c.count;
  // The blend's constant (every join's; sphere_chain checked that they are equal).
  uint32_t kconst = 0;
  for (uint32_t i = 0; i < code.size(); ++i)
    if (code[i].op == Op::SmoothMin) kconst = code[i].c;
  const double k = c.k;
  // The forms, forward: the running value's and each sphere's distance's, and for each join
  // the range of t = (the running value before it) - (its sphere's distance).
  w.t_lo.assign(m, 0.0);
  w.t_hi.assign(m, 0.0);
  const double ey = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
  // The spheres' forms first, in arrays (a loop the compiler vectorises), then the running
  // value's, one join after another.
  //
  // The form of the float distance |p + o| + r over the box (centre c, half sides e, half
  // diagonal ey). With x = c + o and y = p - c: |x| + u . y <= |x + y| <= |x| + u . y + |y|^2 /
  // (2 |x|), u = x / |x| (convexity, and sqrt(s^2 + v) <= s + v / (2 s)); near the centre,
  // |x| -+ |y| instead.
  w.forms.resize(size_t(m) * kFormRows);
  double* const F = w.forms.data();
  double *dk = F, *g0 = F + m, *g1 = F + 2 * m, *g2 = F + 3 * m, *dlo = F + 4 * m, *dhi = F + 5 * m,
         *dsp = F + 6 * m, *rad = F + 7 * m;
  for (uint32_t j = 0; j < m; ++j) {
    const Instr& in = code[w.dist3[j]];
    g0[j] = ctr[0] + offset_of(in, 0), g1[j] = ctr[1] + offset_of(in, 1), g2[j] = ctr[2] + offset_of(in, 2);
    rad[j] = in.imm;
  }
  bool far = false;
  for (uint32_t j = 0; j < m; ++j) {
    const double x0 = g0[j], x1 = g1[j], x2 = g2[j], r = rad[j];
    const double len = std::sqrt(x0 * x0 + x1 * x1 + x2 * x2);
    const double round = kRound * (len + ey + std::fabs(r)) + kTiny;
    const bool big = len > 2.0 * ey;
    const double inv = 1.0 / len;
    far = far || !(len + ey + std::fabs(r) < kFar);
    dk[j] = len + r;
    g0[j] = big ? x0 * inv : 0.0;
    g1[j] = big ? x1 * inv : 0.0;
    g2[j] = big ? x2 * inv : 0.0;
    dlo[j] = big ? -round : std::max(0.0, len - ey) - len - round;
    dhi[j] = big ? 0.5 * ey * ey * inv + round : ey + round;
    dsp[j] = std::fabs(g0[j]) * e[0] + std::fabs(g1[j]) * e[1] + std::fabs(g2[j]) * e[2];
  }
  if (far) return false;
  auto form_of = [&](uint32_t j) { return Form{dk[j], {g0[j], g1[j], g2[j]}, dlo[j], dhi[j]}; };
  Form run = form_of(0);
  double run_sp = dsp[0];
  // The running value's range: its form's, met with interval arithmetic's (smooth_min grows
  // with each argument, so it lies between its values at the ranges' corners).
  double run_lo = dk[0] - dsp[0] + dlo[0], run_hi = dk[0] + dsp[0] + dhi[0];
  for (uint32_t j = 1; j < m; ++j) {
    const Form d = form_of(j);
    const double d_lo = dk[j] - dsp[j] + dlo[j], d_hi = dk[j] + dsp[j] + dhi[j];
    const Form t = difference(run, d);
    const double t_sp = spread(t, e);
    const double tl = std::max(t.k0 - t_sp + t.lo, run_lo - d_hi), th = std::min(t.k0 + t_sp + t.hi, run_hi - d_lo);
    w.t_lo[j] = tl, w.t_hi[j] = th;
    if (tl >= k) {
      run = d, run_sp = dsp[j];  // the blend is off: the formula gives d exactly
      run_lo = d_lo, run_hi = d_hi;
    } else if (th > -k) {
      const double round = kRound * (std::max(std::fabs(run_lo), std::fabs(run_hi)) +
                                     std::max(std::fabs(d_lo), std::fabs(d_hi)) + k) + kTiny;
      const double corner_lo = d_lo + phi(run_lo - d_lo, k) - round, corner_hi = d_hi + phi(run_hi - d_hi, k) + round;
      run = smooth_form(run, run_sp, d, dsp[j], t, t_sp, tl, th, k, e, round, &run_sp);
      run_lo = std::max(corner_lo, run.k0 - run_sp + run.lo);
      run_hi = std::min(corner_hi, run.k0 + run_sp + run.hi);
    }  // (else run exactly)
  }
  // What can go, exactly: everything before the last join whose sphere lies below the running
  // value by k or more (the formula then gives the sphere's distance, bit for bit), and after
  // it each sphere that lies above the running value by k or more (the formula gives the
  // running value). The running value after a restart is the original's, float for float, so
  // the later joins' ranges hold for the trimmed chain as they are.
  w.keep.assign(m, 1);
  uint32_t start = 0;
  for (uint32_t j = m - 1; j >= 1; --j)
    if (w.t_lo[j] >= k) {
      start = j;
      break;
    }
  for (uint32_t j = 0; j < start; ++j) w.keep[j] = 0;
  uint32_t kept = start == 0;  // (sphere 0 itself, without a restart)
  for (uint32_t j = std::max(start, 1u); j < m; ++j) {
    if (j != start && w.t_hi[j] <= -k) w.keep[j] = 0;
    kept += w.keep[j];
  }
  if (kept == m) return false;
  {
    // The trimmed chain: the blend (if two spheres are left), the kept spheres joined in
    // order, the cap.
    out->dim = tape.dim;
    out->code.clear();
    if (kept >= 2) out->code.push_back(code[kconst]);
    uint32_t acc = UINT32_MAX;
    for (uint32_t j = 0; j < m; ++j) {
      if (!w.keep[j]) continue;
      out->code.push_back(code[w.dist3[j]]);
      const uint32_t d = static_cast<uint32_t>(out->code.size() - 1);
      if (acc != UINT32_MAX) {
        out->code.push_back(Instr{Op::SmoothMin, acc, d, 0, 0.f});
        acc = d + 1;
      } else {
        acc = d;
      }
    }
    if (c.capped) {
      out->code.push_back(Instr{Op::Const, 0, 0, 0, c.cap});
      out->code.push_back(Instr{Op::Min, acc, static_cast<uint32_t>(out->code.size() - 1), 0, 0.f});
    }
  }
  return true;
}

}  // namespace sdfray
