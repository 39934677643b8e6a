#include "ncs/core/design_codec.hpp"

#include <fmt/format.h>

#include <cmath>
#include <concepts>
#include <cstring>
#include <limits>
#include <type_traits>
#include <vector>

namespace ncs {

namespace {

// "NCSDESGN", then a format version; a new field is a new version.
constexpr char kMagic[8] = {'N', 'C', 'S', 'D', 'E', 'S', 'G', 'N'};
constexpr std::uint32_t kVersion = 1;
// No matrix of a design is larger than this on a side (the joint loop is 2n + m).
constexpr std::int64_t kMaxSide = 1 << 20;

template <class T, class U>
concept Is = std::same_as<std::remove_const_t<T>, U>;

// One list of fields, walked by the writer and the reader alike.
template <class A, Is<OperatingPoint> T>
void visit(A& a, T& v) {
  a("op.x", v.x), a("op.u", v.u), a("op.y", v.y);
}
template <class A, Is<StateSpace> T>
void visit(A& a, T& v) {
  a("A", v.A), a("B", v.B), a("C", v.C), a("D", v.D), a("Ts", v.Ts);
}
template <class A, Is<ModeTest> T>
void visit(A& a, T& v) {
  a("eigenvalue", v.eigenvalue), a("stable", v.stable);
  a("rank_controllable", v.rank_controllable), a("rank_observable", v.rank_observable);
  a("controllable", v.controllable), a("observable", v.observable);
}
template <class A, Is<StructuralReport> T>
void visit(A& a, T& v) {
  a("n", v.n), a("rank_controllability", v.rank_controllability);
  a("rank_observability", v.rank_observability), a("controllable", v.controllable);
  a("observable", v.observable), a("stabilizable", v.stabilizable);
  a("detectable", v.detectable), a("modes", v.modes);
}
template <class A, Is<ObserverDesign> T>
void visit(A& a, T& v) {
  a("L", v.L), a("M", v.M), a("P_prior", v.P_prior), a("eig", v.eig);
}
template <class A, Is<SeparationCheck> T>
void visit(A& a, T& v) {
  a("eig_joint", v.eig_joint), a("eig_union", v.eig_union), a("error", v.error);
}
template <class A, Is<DelayedZoh> T>
void visit(A& a, T& v) {
  a("Phi", v.Phi), a("Gamma0", v.Gamma0), a("Gamma1", v.Gamma1), a("C", v.C), a("D", v.D);
  a("Ts", v.Ts), a("delay_s", v.delay_s), a("whole_periods", v.whole_periods);
  a("fraction_s", v.fraction_s);
}
template <class A, Is<StationaryCovariance> T>
void visit(A& a, T& v) {
  a("arrival", v.arrival), a("command_arrival", v.command_arrival);
  a("missing_command", v.missing_command), a("mean_square_radius", v.mean_square_radius);
  a("exists", v.exists), a("joint", v.joint);
  a("F_arrived", v.F_arrived), a("F_undelivered", v.F_undelivered), a("F_lost", v.F_lost);
  a("G_arrived", v.G_arrived), a("G_undelivered", v.G_undelivered), a("G_lost", v.G_lost);
}
template <class A, Is<SystemDesign> T>
void visit(A& a, T& v) {
  a("op", v.op), a("model", v.model), a("discrete", v.discrete);
  a("structure", v.structure), a("structure_continuous", v.structure_continuous);
  a("invariant_zeros", v.invariant_zeros);
  a("invariant_zeros_discrete", v.invariant_zeros_discrete);
  a("K", v.K), a("Nx", v.Nx), a("Nu", v.Nu), a("eig_controller", v.eig_controller);
  a("observer", v.observer), a("separation", v.separation), a("P0", v.P0);
  a("delayed", v.delayed), a("eig_controller_delayed", v.eig_controller_delayed);
  a("stationary_nominal", v.stationary_nominal), a("stationary_lossy", v.stationary_lossy);
}

class Writer {
 public:
  std::string out;

  void raw(const void* p, std::size_t n) {
    if (n != 0) out.append(static_cast<const char*>(p), n);  // an empty matrix's data() is null
  }
  void operator()(const char*, double v) { raw(&v, sizeof v); }
  void operator()(const char*, bool v) { out += v ? '\1' : '\0'; }
  void operator()(const char*, int v) { (*this)("", static_cast<std::int64_t>(v)); }
  void operator()(const char*, std::int64_t v) { raw(&v, sizeof v); }
  void operator()(const char*, MissingCommand v) { out += static_cast<char>(v); }
  void operator()(const char*, const Complex& z) {
    (*this)("", z.real());
    (*this)("", z.imag());
  }
  void operator()(const char*, const Matrix& M) {
    (*this)("", static_cast<std::int64_t>(M.rows()));
    (*this)("", static_cast<std::int64_t>(M.cols()));
    raw(M.data(), static_cast<std::size_t>(M.size()) * sizeof(double));
  }
  void operator()(const char*, const Vector& v) {
    (*this)("", static_cast<std::int64_t>(v.size()));
    raw(v.data(), static_cast<std::size_t>(v.size()) * sizeof(double));
  }
  void operator()(const char*, const ComplexVector& zs) {
    (*this)("", static_cast<std::int64_t>(zs.size()));
    for (const auto& z : zs) (*this)("", z);
  }
  void operator()(const char*, const std::vector<ModeTest>& modes) {
    (*this)("", static_cast<std::int64_t>(modes.size()));
    for (const auto& m : modes) visit(*this, m);
  }
  template <class T>
  void operator()(const char*, const T& fields) {
    visit(*this, fields);
  }
};

class Reader {
 public:
  Reader(std::string_view in, std::string_view source) : in_(in), source_(source) {}

  [[noreturn]] void fail(std::string_view what) const {
    throw DesignDecodeError(
        fmt::format("{}: {} (field {}, byte {} of {})", source_, what, field_, at_, in_.size()));
  }
  // For what is wrong with the design read, not with a field being read.
  [[noreturn]] void refuse(std::string_view what) const {
    throw DesignDecodeError(fmt::format("{}: {} ({} bytes read)", source_, what, in_.size()));
  }
  std::size_t left() const { return in_.size() - at_; }
  void raw(void* p, std::size_t n) {
    if (n > left()) fail(fmt::format("truncated: {} bytes needed, {} left", n, left()));
    if (n != 0) std::memcpy(p, in_.data() + at_, n);
    at_ += n;
  }
  std::string_view take(std::size_t n) {
    if (n > left()) fail(fmt::format("truncated: {} bytes needed, {} left", n, left()));
    const auto s = in_.substr(at_, n);
    at_ += n;
    return s;
  }

  void operator()(const char* name, double& v) {
    field_ = name;
    raw(&v, sizeof v);
  }
  void operator()(const char* name, bool& v) {
    field_ = name;
    unsigned char b = 0;
    raw(&b, 1);
    if (b > 1) fail(fmt::format("a flag of {}, neither 0 nor 1", b));
    v = b == 1;
  }
  void operator()(const char* name, std::int64_t& v) {
    field_ = name;
    raw(&v, sizeof v);
  }
  void operator()(const char* name, int& v) {
    std::int64_t x = 0;
    (*this)(name, x);
    if (x < std::numeric_limits<int>::min() || x > std::numeric_limits<int>::max())
      fail(fmt::format("{} does not fit an int", x));
    v = static_cast<int>(x);
  }
  void operator()(const char* name, MissingCommand& v) {
    field_ = name;
    unsigned char b = 0;
    raw(&b, 1);
    if (b != static_cast<unsigned char>(MissingCommand::kHold) &&
        b != static_cast<unsigned char>(MissingCommand::kZero))
      fail(fmt::format("no missing-command rule is numbered {}", b));
    v = static_cast<MissingCommand>(b);
  }
  void operator()(const char* name, Complex& z) {
    double re = 0.0, im = 0.0;
    (*this)(name, re);
    (*this)(name, im);
    z = {re, im};
  }
  void operator()(const char* name, Matrix& M) {
    const std::int64_t rows = side(name), cols = side(name);
    reserve(name, rows * cols, sizeof(double));
    M.resize(rows, cols);
    raw(M.data(), static_cast<std::size_t>(M.size()) * sizeof(double));
  }
  void operator()(const char* name, Vector& v) {
    const std::int64_t n = side(name);
    reserve(name, n, sizeof(double));
    v.resize(n);
    raw(v.data(), static_cast<std::size_t>(n) * sizeof(double));
  }
  void operator()(const char* name, ComplexVector& zs) {
    const std::int64_t n = side(name);
    reserve(name, n, 2 * sizeof(double));
    zs.resize(static_cast<std::size_t>(n));
    for (auto& z : zs) (*this)(name, z);
  }
  void operator()(const char* name, std::vector<ModeTest>& modes) {
    const std::int64_t n = side(name);
    reserve(name, n, 2 * sizeof(double) + 2 * sizeof(std::int64_t) + 3);
    modes.resize(static_cast<std::size_t>(n));
    for (auto& m : modes) visit(*this, m);
  }
  template <class T>
  void operator()(const char*, T& fields) {
    visit(*this, fields);
  }

 private:
  std::int64_t side(const char* name) {
    std::int64_t n = 0;
    (*this)(name, n);
    if (n < 0 || n > kMaxSide) fail(fmt::format("a size of {}", n));
    return n;
  }
  // Refuses a count whose elements the remaining bytes cannot hold, before allocating.
  void reserve(const char* name, std::int64_t count, std::size_t bytes_each) {
    field_ = name;
    if (static_cast<std::uint64_t>(count) > left() / bytes_each)
      fail(fmt::format("{} elements of {} bytes, {} bytes left", count, bytes_each, left()));
  }

  std::string_view in_;
  std::string_view source_;
  std::size_t at_ = 0;
  const char* field_ = "header";
};

void check_size(const Reader& r, const char* name, const Matrix& M, Eigen::Index rows,
                Eigen::Index cols) {
  if (M.rows() != rows || M.cols() != cols)
    r.refuse(fmt::format("{} is {}x{}, the scenario's model needs {}x{}", name, M.rows(), M.cols(),
                         rows, cols));
}

void check_size(const Reader& r, const char* name, const Vector& v, Eigen::Index n) {
  if (v.size() != n)
    r.refuse(fmt::format("{} has {} elements, the scenario's model needs {}", name, v.size(), n));
}

template <class M>
void check_finite(const Reader& r, const char* name, const M& values) {
  if (!values.allFinite()) r.refuse(fmt::format("{} holds a NaN or an infinity", name));
}

// What the processes compute with must fit the scenario's model: each matrix they index
// or multiply by its sizes, every number finite (design_system makes no other), and the
// known delay the one this scenario's links add up to, within the estimator's command ring.
void check_fits(const Reader& r, const SystemDesign& d, const Scenario& s) {
  const Eigen::Index n = s.model->n(), m = s.model->m(), p = s.model->p();
  const auto matrix = [&](const char* name, const Matrix& M, Eigen::Index rows, Eigen::Index cols) {
    check_size(r, name, M, rows, cols);
    check_finite(r, name, M);
  };
  const auto vector = [&](const char* name, const Vector& v, Eigen::Index size) {
    check_size(r, name, v, size);
    check_finite(r, name, v);
  };
  vector("op.x", d.op.x, n);
  vector("op.u", d.op.u, m);
  vector("op.y", d.op.y, p);
  matrix("discrete.A", d.discrete.A, n, n);
  matrix("discrete.B", d.discrete.B, n, m);
  matrix("discrete.C", d.discrete.C, p, n);
  matrix("discrete.D", d.discrete.D, p, m);
  matrix("K", d.K, m, n);
  matrix("observer.L", d.observer.L, n, p);
  matrix("observer.M", d.observer.M, n, p);
  matrix("observer.P_prior", d.observer.P_prior, n, n);
  matrix("P0", d.P0, n, n);
  // The controller multiplies them by the set-point, which has p entries or none.
  const Eigen::Index set_points = s.controller.reference.size() > 0 ? p : 0;
  matrix("Nx", d.Nx, set_points > 0 ? n : 0, set_points);
  matrix("Nu", d.Nu, set_points > 0 ? m : 0, set_points);
  matrix("delayed.Phi", d.delayed.Phi, n, n);
  matrix("delayed.Gamma0", d.delayed.Gamma0, n, m);
  matrix("delayed.Gamma1", d.delayed.Gamma1, n, m);
  matrix("delayed.C", d.delayed.C, p, n);
  matrix("delayed.D", d.delayed.D, p, m);
  for (const Complex& z : d.invariant_zeros_discrete)
    if (!std::isfinite(z.real()) || !std::isfinite(z.imag()))
      r.refuse("invariant_zeros_discrete holds a NaN or an infinity");
  const DelayedZoh& z = d.delayed;
  if (z.Ts != s.plant.Ts || z.delay_s != known_loop_delay_s(s))
    r.refuse(fmt::format("delayed: Ts = {} s, a known delay of {} s; the scenario's are {} s, {} s",
                         z.Ts, z.delay_s, s.plant.Ts, known_loop_delay_s(s)));
  if (z.whole_periods < 0 || z.whole_periods > kMaxKnownDelayPeriods ||
      !(z.fraction_s >= 0.0 && z.fraction_s < z.Ts))
    r.refuse(fmt::format("delayed: {} whole periods and {} s, not a delay the estimator follows",
                         z.whole_periods, z.fraction_s));
}

}  // namespace

std::size_t max_encoded_design_bytes(const Scenario& scenario, std::size_t text_size) {
  const auto side =
      static_cast<std::size_t>(2 * scenario.model->n() + scenario.model->m() + scenario.model->p());
  // 64 matrices of side² doubles: the design has 14 of at most (2n + m)² and 30 smaller.
  return 64 + text_size + 64 * side * side * sizeof(double);
}

std::string encode_design(const SystemDesign& design, std::string_view scenario_text,
                          std::uint64_t seed) {
  Writer w;
  w.raw(kMagic, sizeof kMagic);
  w.raw(&kVersion, sizeof kVersion);
  w.raw(&seed, sizeof seed);
  const auto text_size = static_cast<std::int64_t>(scenario_text.size());
  w("", text_size);
  w.raw(scenario_text.data(), scenario_text.size());
  visit(w, design);
  return std::move(w.out);
}

SystemDesign decode_design(std::string_view bytes, std::string_view scenario_text,
                           std::uint64_t seed, const Scenario& scenario, std::string_view source) {
  Reader r(bytes, source);
  if (r.take(sizeof kMagic) != std::string_view(kMagic, sizeof kMagic))
    r.fail("not an encoded design");
  std::uint32_t version = 0;
  r.raw(&version, sizeof version);
  if (version != kVersion)
    r.fail(fmt::format("format version {}, this build reads {}", version, kVersion));
  std::uint64_t made_for_seed = 0;
  r.raw(&made_for_seed, sizeof made_for_seed);
  if (made_for_seed != seed)
    r.fail(fmt::format("solved for seed {}, this process runs seed {}", made_for_seed, seed));
  std::int64_t text_size = 0;
  r("scenario text", text_size);
  if (text_size < 0 || static_cast<std::uint64_t>(text_size) > r.left())
    r.fail(fmt::format("a scenario text of {} bytes", text_size));
  if (r.take(static_cast<std::size_t>(text_size)) != scenario_text)
    r.fail("solved for another scenario text than this process read");
  SystemDesign d;
  visit(r, d);
  if (r.left() != 0) r.fail(fmt::format("{} bytes after the design", r.left()));
  check_fits(r, d, scenario);
  return d;
}

}  // namespace ncs
