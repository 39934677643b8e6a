// Wrappers over SLICOT 5.0 (the Debian 12 libslicot) and one LAPACK routine.
//
// The argument lists below are those of the SLICOT 5.0 Fortran headers; for these seven
// routines they are unchanged up to the current SLICOT-Reference (5.8). Every size is
// validated here before the call. Should an argument still be illegal, SLICOT, LAPACK and
// BLAS call XERBLA, whose reference version prints and STOPs the process; the XERBLA
// below replaces it, records what was wrong and returns, so the routine returns INFO < 0
// and the wrapper throws NumericalError naming the routine and the argument.
#include "ncs/core/slicot.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <initializer_list>
#include <limits>
#include <mutex>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace {

using fint = int;          // Fortran default INTEGER and LOGICAL: 4 bytes with gfortran on LP64
using flen = std::size_t;  // gfortran >= 8 passes hidden CHARACTER lengths as size_t

}  // namespace

// Every argument by pointer; one hidden length per CHARACTER argument, appended in order.
extern "C" {
void sb02od_(const char* dico, const char* jobb, const char* fact, const char* uplo,
             const char* jobl, const char* sort, const fint* n, const fint* m, const fint* p,
             const double* a, const fint* lda, const double* b, const fint* ldb, double* q,
             const fint* ldq, double* r, const fint* ldr, double* l, const fint* ldl, double* rcond,
             double* x, const fint* ldx, double* alfar, double* alfai, double* beta, double* s,
             const fint* lds, double* t, const fint* ldt, double* u, const fint* ldu,
             const double* tol, fint* iwork, double* dwork, const fint* ldwork, fint* bwork,
             fint* info, flen dico_len, flen jobb_len, flen fact_len, flen uplo_len, flen jobl_len,
             flen sort_len);

void sb01bd_(const char* dico, const fint* n, const fint* m, const fint* np, const double* alpha,
             double* a, const fint* lda, const double* b, const fint* ldb, double* wr, double* wi,
             fint* nfp, fint* nap, fint* nup, double* f, const fint* ldf, double* z,
             const fint* ldz, const double* tol, double* dwork, const fint* ldwork, fint* iwarn,
             fint* info, flen dico_len);

void ab08nd_(const char* equil, const fint* n, const fint* m, const fint* p, const double* a,
             const fint* lda, const double* b, const fint* ldb, const double* c, const fint* ldc,
             const double* d, const fint* ldd, fint* nu, fint* rank, fint* dinfz, fint* nkror,
             fint* nkrol, fint* infz, fint* kronr, fint* kronl, double* af, const fint* ldaf,
             double* bf, const fint* ldbf, const double* tol, fint* iwork, double* dwork,
             const fint* ldwork, fint* info, flen equil_len);

void mb05od_(const char* balanc, const fint* n, const fint* ndiag, const double* delta, double* a,
             const fint* lda, fint* mdig, fint* idig, fint* iwork, double* dwork,
             const fint* ldwork, fint* iwarn, fint* info, flen balanc_len);

void ab01nd_(const char* jobz, const fint* n, const fint* m, double* a, const fint* lda, double* b,
             const fint* ldb, fint* ncont, fint* indcon, fint* nblk, double* z, const fint* ldz,
             double* tau, const double* tol, fint* iwork, double* dwork, const fint* ldwork,
             fint* info, flen jobz_len);

void sb03md_(const char* dico, const char* job, const char* fact, const char* trana, const fint* n,
             double* a, const fint* lda, double* u, const fint* ldu, double* c, const fint* ldc,
             double* scale, double* sep, double* ferr, double* wr, double* wi, fint* iwork,
             double* dwork, const fint* ldwork, fint* info, flen dico_len, flen job_len,
             flen fact_len, flen trana_len);

void sb04pd_(const char* dico, const char* facta, const char* factb, const char* trana,
             const char* tranb, const fint* isgn, const fint* m, const fint* n, const double* a,
             const fint* lda, const double* u, const fint* ldu, const double* b, const fint* ldb,
             const double* v, const fint* ldv, double* c, const fint* ldc, double* scale,
             double* dwork, const fint* ldwork, fint* info, flen dico_len, flen facta_len,
             flen factb_len, flen trana_len, flen tranb_len);

// SELECT is not referenced with SORT = 'N', nor BWORK.
void dgees_(const char* jobvs, const char* sort, fint (*select)(const double*, const double*),
            const fint* n, double* a, const fint* lda, fint* sdim, double* wr, double* wi,
            double* vs, const fint* ldvs, double* work, const fint* lwork, fint* bwork, fint* info,
            flen jobvs_len, flen sort_len);

void dggev_(const char* jobvl, const char* jobvr, const fint* n, double* a, const fint* lda,
            double* b, const fint* ldb, double* alphar, double* alphai, double* beta, double* vl,
            const fint* ldvl, double* vr, const fint* ldvr, double* work, const fint* lwork,
            fint* info, flen jobvl_len, flen jobvr_len);
}

namespace ncs::slicot::detail {
namespace {
thread_local IllegalArgument last_illegal_argument;  // one per thread: designs run in parallel
}  // namespace

IllegalArgument take_illegal_argument() {
  return std::exchange(last_illegal_argument, IllegalArgument{});
}
}  // namespace ncs::slicot::detail

// LAPACK's error handler, interposed on the one in liblapack and libblas (their calls to it
// go through the PLT): it records the routine and the argument and returns, as LAPACK's
// documentation allows, instead of printing and stopping the process.
extern "C" void xerbla_(const char* srname, const fint* info, flen srname_len) {
  std::string_view name(srname, srname_len);
  while (!name.empty() && name.back() == ' ') name.remove_suffix(1);  // blank-padded CHARACTER
  ncs::slicot::detail::last_illegal_argument = {std::string(name), *info};
}

namespace ncs::slicot {
namespace {

using Index = Eigen::Index;

constexpr flen kCharLen = 1;  // every mode argument is CHARACTER*1
// Extra workspace per row/column of the problem so LAPACK's blocked kernels (DGEES, DGGES,
// DGEQRF inside the SLICOT routines) can use their usual block size instead of the
// unblocked minimum.
constexpr Index kBlockSize = 64;
// Relative tolerance for the symmetry of Q and R (they are read through one triangle only).
constexpr double kSymmetryTol = 1e-10;
// Imaginary parts below this (relative to max(1, |p|)) make a requested pole real, and
// conjugate partners may differ by this much: poles computed in floating point pair up.
constexpr double kConjugateTol = 1e-10;
// Relative agreement required between eig(A + BF) and the requested poles.
constexpr double kPlacementTol = 1e-6;
// MB05OD: order of the diagonal Padé approximant; 9 is the routine's documented default.
constexpr fint kPadeOrder = 9;
// DGGEV minimum workspace is 8 N.
constexpr Index kDggevWorkPerN = 8;

// ---- argument validation -------------------------------------------------------------

fint to_fint(Index value, std::string_view what) {
  if (value > std::numeric_limits<fint>::max()) {
    throw std::invalid_argument(std::string(what) +
                                " is too large for a Fortran INTEGER: " + std::to_string(value));
  }
  return static_cast<fint>(value);
}

fint leading_dim(Index rows) { return to_fint(std::max<Index>(1, rows), "leading dimension"); }

std::string shape(Index rows, Index cols) {
  return std::to_string(rows) + "x" + std::to_string(cols);
}

void require_shape(std::string_view fn, std::string_view name, const Matrix& M, Index rows,
                   Index cols) {
  if (M.rows() != rows || M.cols() != cols) {
    throw std::invalid_argument(std::string(fn) + ": " + std::string(name) + " must be " +
                                shape(rows, cols) + ", got " + shape(M.rows(), M.cols()));
  }
  if (!M.allFinite()) {
    throw std::invalid_argument(std::string(fn) + ": " + std::string(name) +
                                " contains NaN or Inf");
  }
}

void require_square(std::string_view fn, std::string_view name, const Matrix& M) {
  if (M.rows() != M.cols()) {
    throw std::invalid_argument(std::string(fn) + ": " + std::string(name) +
                                " must be square, got " + shape(M.rows(), M.cols()));
  }
  require_shape(fn, name, M, M.rows(), M.cols());
}

void require_symmetric(std::string_view fn, std::string_view name, const Matrix& M) {
  const double scale = std::max(1.0, M.lpNorm<Eigen::Infinity>());
  if ((M - M.transpose()).lpNorm<Eigen::Infinity>() > kSymmetryTol * scale) {
    throw std::invalid_argument(std::string(fn) + ": " + std::string(name) + " must be symmetric");
  }
}

// ---- INFO reporting ------------------------------------------------------------------

// Every wrapper calls this just before its Fortran routine. A routine nested in an earlier
// call may have reported through XERBLA while the outer one returned INFO > 0; that report
// must not be appended to the message of a later, unrelated INFO < 0.
void forget_earlier_reports() { static_cast<void>(detail::take_illegal_argument()); }

[[noreturn]] void throw_illegal_argument(std::string_view routine, fint info,
                                         std::initializer_list<std::string_view> names) {
  const auto position = static_cast<std::size_t>(-info);
  const std::string name =
      position <= names.size() ? std::string(names.begin()[position - 1]) : "?";
  // XERBLA names the routine that refused, which may be one the called routine calls.
  const detail::IllegalArgument reported = detail::take_illegal_argument();
  const std::string by = reported.routine.empty() ? ""
                                                  : "; XERBLA: " + reported.routine + " argument " +
                                                        std::to_string(reported.argument);
  throw NumericalError(std::string(routine) + ": INFO=" + std::to_string(info) + ": argument " +
                       std::to_string(position) + " (" + name +
                       ") had an illegal value (a bug in the wrapper" + by + ")");
}

[[noreturn]] void throw_info(std::string_view routine, fint info, std::string_view meaning) {
  throw NumericalError(std::string(routine) + ": INFO=" + std::to_string(info) + ": " +
                       std::string(meaning));
}

std::string format_complex(Complex z) {
  std::ostringstream out;
  out << z.real();
  if (z.imag() != 0.0) out << (z.imag() < 0.0 ? "-" : "+") << std::abs(z.imag()) << "i";
  return out.str();
}

std::string format_list(const ComplexVector& values) {
  std::string text;
  for (const Complex& z : values) text += (text.empty() ? "" : ", ") + format_complex(z);
  return text;
}

ComplexVector eigenvalues(const Matrix& M) {
  if (M.rows() == 0) return {};
  const Eigen::EigenSolver<Matrix> solver(M, /*computeEigenvectors=*/false);
  if (solver.info() != Eigen::Success) {
    throw NumericalError("eigenvalue computation (Eigen real Schur) did not converge");
  }
  const Eigen::VectorXcd values = solver.eigenvalues();
  return {values.begin(), values.end()};
}

// ---- pole placement helpers ----------------------------------------------------------

double pole_scale(Complex p) { return std::max(1.0, std::abs(p)); }

// Splits `poles` into SB01BD's WR/WI with each complex pair stored consecutively
// (positive imaginary part first). Throws if the set is not closed under conjugation.
std::pair<std::vector<double>, std::vector<double>> conjugate_ordered(const ComplexVector& poles) {
  std::vector<double> wr;
  std::vector<double> wi;
  std::vector<bool> used(poles.size(), false);
  for (std::size_t i = 0; i < poles.size(); ++i) {
    const Complex p = poles[i];
    if (!std::isfinite(p.real()) || !std::isfinite(p.imag())) {
      throw std::invalid_argument("place_poles_sb01bd: pole " + std::to_string(i) +
                                  " is not finite");
    }
    if (used[i]) continue;
    used[i] = true;
    if (std::abs(p.imag()) <= kConjugateTol * pole_scale(p)) {
      wr.push_back(p.real());
      wi.push_back(0.0);
      continue;
    }
    std::size_t partner = poles.size();
    for (std::size_t j = i + 1; j < poles.size() && partner == poles.size(); ++j) {
      if (!used[j] && std::abs(poles[j] - std::conj(p)) <= kConjugateTol * pole_scale(p)) {
        partner = j;
      }
    }
    if (partner == poles.size()) {
      throw std::invalid_argument(
          "place_poles_sb01bd: poles are not closed under "
          "conjugation: " +
          format_complex(p) + " has no conjugate partner");
    }
    used[partner] = true;
    const double im = std::abs(p.imag());
    wr.insert(wr.end(), {p.real(), p.real()});
    wi.insert(wi.end(), {im, -im});
  }
  return {wr, wi};
}

// Largest distance from a requested pole to its (greedily) matched achieved eigenvalue,
// relative to the size of the requested set.
double relative_mismatch(const ComplexVector& wanted, ComplexVector achieved) {
  double scale = 1.0;
  for (const Complex& p : wanted) scale = std::max(scale, std::abs(p));
  double worst = 0.0;
  for (const Complex& p : wanted) {
    const auto nearest =
        std::min_element(achieved.begin(), achieved.end(),
                         [p](Complex x, Complex y) { return std::abs(x - p) < std::abs(y - p); });
    worst = std::max(worst, std::abs(*nearest - p));
    achieved.erase(nearest);
  }
  return worst / scale;
}

// SLICOT is Fortran 77, which gfortran may compile with a routine's large local arrays in
// static storage: two threads in one routine would share them. Designs run side by side in
// `ncs experiments`, so one Fortran call at a time (a design makes a handful), except for
// SB02OD, AB08ND, DGGEV and DGEES, whose call trees are checked to keep no static state.
std::mutex& fortran_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

// ---- SB02OD: algebraic Riccati equations -----------------------------------------------

RiccatiSolution solve_riccati(TimeDomain domain, const Matrix& A, const Matrix& B, const Matrix& Q,
                              const Matrix& R) {
  constexpr std::string_view kFn = "solve_riccati";
  require_square(kFn, "A", A);
  const Index n = A.rows();
  const Index m = B.cols();
  require_shape(kFn, "B", B, n, m);
  require_shape(kFn, "Q", Q, n, n);
  require_shape(kFn, "R", R, m, m);
  require_symmetric(kFn, "Q", Q);
  require_symmetric(kFn, "R", R);
  const bool continuous = domain == TimeDomain::kContinuous;
  // In the continuous case R⁻¹ enters the equation directly; the discrete case only needs
  // R + BᵀXB invertible, which SB02OD itself detects.
  if (continuous && Eigen::LLT<Matrix>(R).info() != Eigen::Success) {
    throw DesignError("solve_riccati: R is singular or not positive definite");
  }

  const fint N = to_fint(n, "n");
  const fint M = to_fint(m, "m");
  const fint P = 0;  // only used when Q or R are given factored (FACT != 'N')
  const Index nn = 2 * n;
  const Index nnm = nn + m;
  const fint lda = leading_dim(n);
  const fint ldb = leading_dim(n);
  const fint ldq = leading_dim(n);
  const fint ldr = leading_dim(m);
  const fint ldl = 1;  // L is not referenced with JOBL = 'Z'
  const fint ldx = leading_dim(n);
  const fint lds = leading_dim(nnm);
  const fint ldt = leading_dim(nnm);
  const fint ldu = leading_dim(nn);
  // SB02OD's documented minimum LDWORK for JOBB = 'B'.
  const Index min_work = std::max({7 * (nn + 1) + 16, 16 * n, nnm, 3 * m});
  const fint ldwork = to_fint(min_work + kBlockSize * nnm, "SB02OD workspace");

  // SB02OD scales Q and R in place (restoring them on exit): work on copies.
  Matrix q = Q;
  Matrix r = R;
  double l_unused = 0.0;
  Matrix x(n, n);
  std::vector<double> alfar(std::max<Index>(1, nn));
  std::vector<double> alfai(alfar.size());
  std::vector<double> beta(alfar.size());
  std::vector<double> s(static_cast<std::size_t>(lds) * std::max<Index>(1, nnm));
  std::vector<double> t(static_cast<std::size_t>(ldt) * std::max<Index>(1, nn));
  std::vector<double> u(static_cast<std::size_t>(ldu) * std::max<Index>(1, nn));
  std::vector<fint> iwork(std::max<Index>({1, m, nn}));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<fint> bwork(std::max<Index>(1, nn));
  const double tol = 0.0;  // default: machine epsilon
  double rcond = 0.0;
  fint info = 0;

  const char dico = continuous ? 'C' : 'D';
  const char jobb = 'B';  // B and R given
  const char fact = 'N';  // Q and R not factored
  const char uplo = 'U';
  const char jobl = 'Z';  // no cross term
  const char sort = 'S';  // stable eigenvalues first
  {
    // No lock: nothing SB02OD reaches in SLICOT, LAPACK and BLAS (115 functions here) keeps
    // static state, as far as test fortran.reentrant_routines reads the machine code of the
    // libraries ncs loads; so the controller's and the filter's equations run side by side.
    forget_earlier_reports();
    sb02od_(&dico, &jobb, &fact, &uplo, &jobl, &sort, &N, &M, &P, A.data(), &lda, B.data(), &ldb,
            q.data(), &ldq, r.data(), &ldr, &l_unused, &ldl, &rcond, x.data(), &ldx, alfar.data(),
            alfai.data(), beta.data(), s.data(), &lds, t.data(), &ldt, u.data(), &ldu, &tol,
            iwork.data(), dwork.data(), &ldwork, bwork.data(), &info, kCharLen, kCharLen, kCharLen,
            kCharLen, kCharLen, kCharLen);
  }

  constexpr std::string_view kRoutine = "SB02OD";
  switch (info) {
    case 0:
      break;
    case 1:
      throw_info(kRoutine, info,
                 "the extended matrix pencil is singular, possibly due to rounding errors "
                 "([B; R] is rank deficient, so R + BᵀXB cannot be inverted)");
    case 2:
      throw_info(kRoutine, info, "the QZ algorithm failed");
    case 3:
      throw_info(kRoutine, info, "reordering of the generalized eigenvalues failed");
    case 4:
      throw_info(kRoutine, info,
                 "after reordering, roundoff changed some complex eigenvalues so that the "
                 "leading ones no longer satisfy the stability condition (possibly due to "
                 "scaling)");
    case 5:
      throw_info(kRoutine, info,
                 "the stable deflating subspace does not have dimension n: eigenvalues on "
                 "the stability boundary, (A, B) not stabilisable or (Q, A) not detectable");
    case 6:
      throw_info(kRoutine, info,
                 "a singular matrix was encountered while computing X (no stabilising "
                 "solution: check that (A, B) is stabilisable and (Q, A) detectable)");
    default:
      if (info < 0) {
        throw_illegal_argument(
            kRoutine, info,
            {"DICO", "JOBB", "FACT",  "UPLO",  "JOBL",   "SORT",  "N",   "M", "P",   "A",
             "LDA",  "B",    "LDB",   "Q",     "LDQ",    "R",     "LDR", "L", "LDL", "RCOND",
             "X",    "LDX",  "ALFAR", "ALFAI", "BETA",   "S",     "LDS", "T", "LDT", "U",
             "LDU",  "TOL",  "IWORK", "DWORK", "LDWORK", "BWORK", "INFO"});
      }
      throw_info(kRoutine, info, "undocumented error code");
  }

  RiccatiSolution solution;
  solution.X = (x + x.transpose()) / 2.0;
  solution.rcond = rcond;
  solution.closed_loop_eigenvalues.reserve(static_cast<std::size_t>(n));
  for (Index k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    solution.closed_loop_eigenvalues.push_back(Complex(alfar[i], alfai[i]) / beta[i]);
  }
  return solution;
}

// ---- SB01BD: pole placement ------------------------------------------------------------

Matrix place_poles_sb01bd(TimeDomain domain, const Matrix& A, const Matrix& B,
                          const ComplexVector& poles) {
  constexpr std::string_view kFn = "place_poles_sb01bd";
  require_square(kFn, "A", A);
  const Index n = A.rows();
  const Index m = B.cols();
  require_shape(kFn, "B", B, n, m);
  if (static_cast<Index>(poles.size()) != n) {
    throw std::invalid_argument("place_poles_sb01bd: poles must have n = " + std::to_string(n) +
                                " entries, got " + std::to_string(poles.size()));
  }
  auto [wr, wi] = conjugate_ordered(poles);
  if (n == 0) return Matrix(m, 0);

  // SB01BD keeps the eigenvalues with real part (continuous) or modulus (discrete) below
  // ALPHA. Every eigenvalue must be assigned, so ALPHA goes strictly below all of them.
  double alpha = 0.0;  // discrete: no modulus is < 0 (ALPHA >= 0 is required)
  if (domain == TimeDomain::kContinuous) {
    double min_real = std::numeric_limits<double>::infinity();
    for (const Complex& lambda : eigenvalues(A)) min_real = std::min(min_real, lambda.real());
    alpha = min_real - 1.0 - std::abs(min_real);
  }

  const fint N = to_fint(n, "n");
  const fint M = to_fint(m, "m");
  const fint NP = N;
  const fint lda = leading_dim(n);
  const fint ldb = leading_dim(n);
  const fint ldf = leading_dim(m);
  const fint ldz = leading_dim(n);
  // SB01BD's documented minimum LDWORK.
  const Index min_work = std::max({Index{1}, 5 * m, 5 * n, 2 * n + 4 * m});
  const fint ldwork = to_fint(min_work + kBlockSize * n, "SB01BD workspace");

  Matrix a = A;  // overwritten by Z'(A + BF)Z
  std::vector<double> f(static_cast<std::size_t>(ldf) * static_cast<std::size_t>(n));
  Matrix z(n, n);
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  const double tol = 0.0;  // default: n·eps·max(‖A‖₁, ‖B‖₁)
  fint nfp = 0;
  fint nap = 0;
  fint nup = 0;
  fint iwarn = 0;  // count of ‖F‖ > 100‖A‖/‖B‖ steps: the result is still checked below
  fint info = 0;
  const char dico = domain == TimeDomain::kContinuous ? 'C' : 'D';
  {
    const std::lock_guard lock(fortran_mutex());
    forget_earlier_reports();
    sb01bd_(&dico, &N, &M, &NP, &alpha, a.data(), &lda, B.data(), &ldb, wr.data(), wi.data(), &nfp,
            &nap, &nup, f.data(), &ldf, z.data(), &ldz, &tol, dwork.data(), &ldwork, &iwarn, &info,
            kCharLen);
  }

  // SB01BD leaves the uncontrollable eigenvalues it detected in the trailing NUP×NUP block.
  const auto uncontrollable_error = [&] {
    const Matrix block = a.bottomRightCorner(nup, nup);
    return DesignError(
        "place_poles_sb01bd: the requested poles cannot be assigned: "
        "uncontrollable eigenvalue(s) of A that cannot be moved: " +
        format_list(eigenvalues(block)));
  };
  constexpr std::string_view kRoutine = "SB01BD";
  switch (info) {
    case 0:
      break;
    case 1:
      throw_info(kRoutine, info, "the reduction of A to real Schur form failed");
    case 2:
      throw_info(kRoutine, info,
                 "reordering of the real Schur form of A, or of Z'(A + BF)Z, failed");
    case 3:
    case 4:
      if (nup > 0) throw uncontrollable_error();
      throw_info(kRoutine, info,
                 info == 3 ? "fewer eigenvalues to assign than assignable ones"
                           : "attempt to place a complex pair on a real eigenvalue");
    default:
      if (info < 0) {
        throw_illegal_argument(kRoutine, info,
                               {"DICO", "N",   "M",   "NP",    "ALPHA",  "A",     "LDA", "B",
                                "LDB",  "WR",  "WI",  "NFP",   "NAP",    "NUP",   "F",   "LDF",
                                "Z",    "LDZ", "TOL", "DWORK", "LDWORK", "IWARN", "INFO"});
      }
      throw_info(kRoutine, info, "undocumented error code");
  }

  Matrix F = Eigen::Map<const Matrix>(f.data(), ldf, n).topRows(m);
  // Uncontrollable modes are acceptable only where the request happens to contain them,
  // so the achieved spectrum, not NAP, decides.
  const double mismatch = relative_mismatch(poles, eigenvalues(A + B * F));
  if (mismatch > kPlacementTol) {
    if (nup > 0) throw uncontrollable_error();
    throw DesignError("place_poles_sb01bd: SB01BD assigned " + std::to_string(nap) + " of " +
                      std::to_string(n) + " poles; eig(A + BF) misses the request by " +
                      std::to_string(mismatch) + " (relative)");
  }
  return F;
}

// ---- AB08ND: invariant zeros -----------------------------------------------------------

ComplexVector invariant_zeros(const Matrix& A, const Matrix& B, const Matrix& C, const Matrix& D) {
  constexpr std::string_view kFn = "invariant_zeros";
  require_square(kFn, "A", A);
  const Index n = A.rows();
  const Index m = B.cols();
  const Index p = C.rows();
  require_shape(kFn, "B", B, n, m);
  require_shape(kFn, "C", C, p, n);
  require_shape(kFn, "D", D, p, m);

  const fint N = to_fint(n, "n");
  const fint M = to_fint(m, "m");
  const fint P = to_fint(p, "p");
  const fint lda = leading_dim(n);
  const fint ldb = leading_dim(n);
  const fint ldc = leading_dim(p);
  const fint ldd = leading_dim(p);
  const fint ldaf = leading_dim(n + m);
  const fint ldbf = leading_dim(n + p);
  // AB08ND's documented minimum LDWORK (SLICOT 5.0 and later).
  const Index min_work = std::max({Index{1}, std::min(p, m) + std::max(3 * m - 1, n),
                                   std::min(p, n) + std::max({3 * p - 1, n + p, n + m}),
                                   std::min(m, n) + std::max(3 * m - 1, n + m)});
  const fint ldwork = to_fint(min_work + kBlockSize * (n + std::max(m, p)), "AB08ND workspace");

  Matrix af(ldaf, std::max<Index>(1, n + std::min(p, m)));
  Matrix bf(ldbf, std::max<Index>(1, n + m));
  std::vector<fint> infz(std::max<Index>(1, n));
  std::vector<fint> kronr(std::max(n, m) + 1);
  std::vector<fint> kronl(std::max(n, p) + 1);
  std::vector<fint> iwork(std::max<Index>({1, m, p}));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  const double tol = 0.0;  // default: sqrt((n+p)(n+m))·eps
  fint nu = 0;
  fint rank = 0;
  fint dinfz = 0;
  fint nkror = 0;
  fint nkrol = 0;
  fint info = 0;
  const char equil = 'S';  // balance the compound matrix first
  {
    // No lock: AB08ND's call tree keeps no static state (test fortran.reentrant_routines).
    forget_earlier_reports();
    ab08nd_(&equil, &N, &M, &P, A.data(), &lda, B.data(), &ldb, C.data(), &ldc, D.data(), &ldd, &nu,
            &rank, &dinfz, &nkror, &nkrol, infz.data(), kronr.data(), kronl.data(), af.data(),
            &ldaf, bf.data(), &ldbf, &tol, iwork.data(), dwork.data(), &ldwork, &info, kCharLen);
  }
  if (info < 0) {
    throw_illegal_argument(
        "AB08ND", info,
        {"EQUIL", "N",    "M",  "P",    "A",     "LDA",   "B",     "LDB",    "C",     "LDC",
         "D",     "LDD",  "NU", "RANK", "DINFZ", "NKROR", "NKROL", "INFZ",   "KRONR", "KRONL",
         "AF",    "LDAF", "BF", "LDBF", "TOL",   "IWORK", "DWORK", "LDWORK", "INFO"});
  }
  if (info != 0) throw_info("AB08ND", info, "undocumented error code");
  if (nu == 0) return {};

  // The zeros are the generalized eigenvalues of the NU×NU pencil (AF, BF).
  Matrix a_pencil = af.topLeftCorner(nu, nu);
  Matrix b_pencil = bf.topLeftCorner(nu, nu);
  std::vector<double> alphar(static_cast<std::size_t>(nu));
  std::vector<double> alphai(alphar.size());
  std::vector<double> beta(alphar.size());
  const fint ld_pencil = nu;
  const fint ld_vectors = 1;  // no eigenvectors requested
  double vectors_unused = 0.0;
  const fint lwork = to_fint(kDggevWorkPerN * nu + kBlockSize * nu, "DGGEV workspace");
  std::vector<double> work(static_cast<std::size_t>(lwork));
  const char no_vectors = 'N';
  {
    // No lock: DGGEV's call tree keeps no static state (test fortran.reentrant_routines).
    forget_earlier_reports();
    dggev_(&no_vectors, &no_vectors, &nu, a_pencil.data(), &ld_pencil, b_pencil.data(), &ld_pencil,
           alphar.data(), alphai.data(), beta.data(), &vectors_unused, &ld_vectors, &vectors_unused,
           &ld_vectors, work.data(), &lwork, &info, kCharLen, kCharLen);
  }
  if (info < 0) {
    throw_illegal_argument("DGGEV", info,
                           {"JOBVL", "JOBVR", "N", "A", "LDA", "B", "LDB", "ALPHAR", "ALPHAI",
                            "BETA", "VL", "LDVL", "VR", "LDVR", "WORK", "LWORK", "INFO"});
  }
  if (info > 0) {
    throw_info("DGGEV", info, info <= nu ? "the QZ iteration failed" : "DHGEQZ or DTGEVC failed");
  }

  ComplexVector zeros;
  const double eps = std::numeric_limits<double>::epsilon();
  for (std::size_t k = 0; k < beta.size(); ++k) {
    const Complex alpha(alphar[k], alphai[k]);
    // |beta| <= eps·|alpha| means |zero| >= 1/eps: an infinite zero, not a finite one.
    if (std::abs(beta[k]) > eps * std::abs(alpha)) zeros.push_back(alpha / beta[k]);
  }
  std::sort(zeros.begin(), zeros.end(), [](Complex x, Complex y) {
    return x.real() != y.real() ? x.real() < y.real() : x.imag() < y.imag();
  });
  return zeros;
}

// ---- MB05OD: matrix exponential --------------------------------------------------------

Matrix matrix_exponential(const Matrix& A, double t) {
  constexpr std::string_view kFn = "matrix_exponential";
  require_square(kFn, "A", A);
  if (!std::isfinite(t)) throw std::invalid_argument("matrix_exponential: t is not finite");
  const Index n = A.rows();
  const fint N = to_fint(n, "n");
  const fint lda = leading_dim(n);
  // MB05OD's documented LDWORK; the routine is unblocked, so more would not help.
  const Index min_work = n > 1 ? n * (2 * n + kPadeOrder + 1) + kPadeOrder : 1;
  const fint ldwork = to_fint(min_work, "MB05OD workspace");

  Matrix result = A;  // overwritten by e^{A t}
  std::vector<fint> iwork(std::max<Index>(1, n));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  fint mdig = 0;
  fint idig = 0;
  fint iwarn = 0;  // accuracy warnings only: the exponential has been computed
  fint info = 0;
  const char balanc = 'S';  // balance (scale) A first
  {
    const std::lock_guard lock(fortran_mutex());
    forget_earlier_reports();
    mb05od_(&balanc, &N, &kPadeOrder, &t, result.data(), &lda, &mdig, &idig, iwork.data(),
            dwork.data(), &ldwork, &iwarn, &info, kCharLen);
  }

  constexpr std::string_view kRoutine = "MB05OD";
  switch (info) {
    case 0:
      return result;
    case 1:
      throw_info(kRoutine, info,
                 "the norm of A·t (after balancing) is too large for an accurate result");
    case 2:
      throw_info(kRoutine, info, "the denominator of the Padé approximant is exactly singular");
    case 3:
      throw_info(kRoutine, info, "the exponential would overflow (t too large)");
    default:
      if (info < 0) {
        throw_illegal_argument(kRoutine, info,
                               {"BALANC", "N", "NDIAG", "DELTA", "A", "LDA", "MDIG", "IDIG",
                                "IWORK", "DWORK", "LDWORK", "IWARN", "INFO"});
      }
      throw_info(kRoutine, info, "undocumented error code");
  }
}

// ---- AB01ND: controllable staircase form ----------------------------------------------

ControllableSplit controllable_split(const Matrix& A, const Matrix& B, double tol) {
  constexpr std::string_view kFn = "controllable_split";
  require_square(kFn, "A", A);
  const Index n = A.rows();
  const Index m = B.cols();
  require_shape(kFn, "B", B, n, m);
  if (!(tol >= 0.0 && tol < 1.0)) {
    throw std::invalid_argument("controllable_split: tol must be in [0, 1), got " +
                                std::to_string(tol));
  }
  ControllableSplit split;
  if (n == 0) return split;
  const fint N = to_fint(n, "n");
  const fint M = to_fint(m, "m");
  const fint lda = leading_dim(n);
  const fint ldb = leading_dim(n);
  const fint ldz = 1;  // JOBZ = 'N': Z is not referenced
  // AB01ND's documented minimum LDWORK, and room for DORMQR's blocked updates.
  const fint ldwork = to_fint(std::max({Index{1}, n, 3 * m}) + kBlockSize * n, "AB01ND workspace");
  Matrix a = A;  // overwritten by the staircase form Zᵀ A Z
  Matrix b = B;
  fint ncont = 0;
  fint indcon = 0;
  std::vector<fint> nblk(static_cast<std::size_t>(n));
  double z_unused = 0.0;
  std::vector<double> tau(static_cast<std::size_t>(n));
  std::vector<fint> iwork(std::max<Index>(1, m));
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  fint info = 0;
  const char jobz = 'N';
  {
    const std::lock_guard lock(fortran_mutex());
    forget_earlier_reports();
    ab01nd_(&jobz, &N, &M, a.data(), &lda, b.data(), &ldb, &ncont, &indcon, nblk.data(), &z_unused,
            &ldz, tau.data(), &tol, iwork.data(), dwork.data(), &ldwork, &info, kCharLen);
  }
  if (info < 0) {
    throw_illegal_argument("AB01ND", info,
                           {"JOBZ", "N", "M", "A", "LDA", "B", "LDB", "NCONT", "INDCON", "NBLK",
                            "Z", "LDZ", "TAU", "TOL", "IWORK", "DWORK", "LDWORK", "INFO"});
  }
  if (info != 0) throw_info("AB01ND", info, "undocumented error code");
  split.controllable_order = ncont;
  split.uncontrollable_block = a.bottomRightCorner(n - ncont, n - ncont);
  return split;
}

// ---- SB03MD: the Stein (discrete Lyapunov) equation -----------------------------------

namespace {

// SB03MD's minimum LDWORK for JOB = 'X' unfactored (max(n², 3n)) and room for DGEES's
// blocked QR. DGEES gets it as SB03MD gave it, so the Schur factors are the same; SB03MD's
// solve keeps it, so MB01RD inside takes the same (blocked) path.
fint stein_workspace(Index n, const char* what) {
  return to_fint(std::max({Index{1}, n * n, 3 * n}) + kBlockSize * n, what);
}

// X with F X Fᵀ − X = scale·C, on F's real Schur form S = Uᵀ F U (SteinSolver's).
Matrix call_sb03md(Matrix& s, Matrix& u, const Matrix& C, double& scale) {
  const Index n = s.rows();
  const fint N = to_fint(n, "n");
  const fint ld = leading_dim(n);
  const fint ldwork = stein_workspace(n, "SB03MD workspace");
  Matrix x = C;                             // overwritten by the solution
  fint iwork_unused = 0;                    // not referenced for JOB = 'X'
  double wr_unused = 0.0, wi_unused = 0.0;  // not referenced for FACT = 'F'
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  double sep_unused = 0.0;
  double ferr_unused = 0.0;
  fint info = 0;
  const char dico = 'D';
  const char job = 'X';
  const char fact = 'F';
  const char trana = 'T';  // op(A) = Aᵀ: op(A)ᵀ X op(A) = F X Fᵀ
  {
    const std::lock_guard lock(fortran_mutex());
    forget_earlier_reports();
    sb03md_(&dico, &job, &fact, &trana, &N, s.data(), &ld, u.data(), &ld, x.data(), &ld, &scale,
            &sep_unused, &ferr_unused, &wr_unused, &wi_unused, &iwork_unused, dwork.data(), &ldwork,
            &info, kCharLen, kCharLen, kCharLen, kCharLen);
  }
  constexpr std::string_view kRoutine = "SB03MD";
  if (info < 0) {
    throw_illegal_argument(
        kRoutine, info,
        {"DICO", "JOB",   "FACT", "TRANA", "N",  "A",  "LDA",   "U",     "LDU",    "C",
         "LDC",  "SCALE", "SEP",  "FERR",  "WR", "WI", "IWORK", "DWORK", "LDWORK", "INFO"});
  }
  if (info == N + 1) {
    throw_info(kRoutine, info,
               "F has almost reciprocal eigenvalues (λᵢλⱼ ≈ 1): F is not Schur stable, so "
               "X = F X Fᵀ + Q has no stationary solution");
  }
  if (info != 0) throw_info(kRoutine, info, "undocumented error code");
  return x;
}

}  // namespace

// The real Schur factorisation F = U S Uᵀ by DGEES, the call SB03MD makes with FACT = 'N'
// (same arguments, stein_workspace), without SB03MD's solve of a zero right-hand side. DGEES
// keeps no static state (fortran.reentrant_routines), so it takes no lock: the design
// factors its two closed-loop blocks side by side.
SteinSolver::SteinSolver(const Matrix& F) {
  constexpr std::string_view kFn = "SteinSolver";
  require_square(kFn, "F", F);
  const Index n = F.rows();
  schur_ = F;
  basis_ = Matrix::Zero(n, n);
  const fint N = to_fint(n, "n");
  const fint ld = leading_dim(n);
  const fint lwork = stein_workspace(n, "DGEES workspace");
  std::vector<double> wr(static_cast<std::size_t>(std::max<Index>(1, n)));
  std::vector<double> wi(wr.size());
  std::vector<double> work(static_cast<std::size_t>(lwork));
  fint sdim = 0;
  fint bwork_unused = 0;
  fint info = 0;
  const char vectors = 'V';
  const char not_ordered = 'N';
  forget_earlier_reports();
  dgees_(&vectors, &not_ordered, nullptr, &N, schur_.data(), &ld, &sdim, wr.data(), wi.data(),
         basis_.data(), &ld, work.data(), &lwork, &bwork_unused, &info, kCharLen, kCharLen);
  constexpr std::string_view kRoutine = "DGEES";
  if (info < 0) {
    throw_illegal_argument(kRoutine, info,
                           {"JOBVS", "SORT", "SELECT", "N", "A", "LDA", "SDIM", "WR", "WI", "VS",
                            "LDVS", "WORK", "LWORK", "BWORK", "INFO"});
  }
  if (info > 0) throw_info(kRoutine, info, "the QR algorithm failed to converge");
  for (Index i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(i);
    eigenvalues_.emplace_back(wr[k], wi[k]);
  }
  for (const Complex& z : eigenvalues_) spectral_radius_ = std::max(spectral_radius_, std::abs(z));
}

Matrix SteinSolver::solve(const Matrix& Q) const {
  constexpr std::string_view kFn = "SteinSolver::solve";
  require_shape(kFn, "Q", Q, schur_.rows(), schur_.cols());
  require_symmetric(kFn, "Q", Q);
  Matrix s = schur_;  // SB03MD reads the factors; copies keep solve() const and reentrant
  Matrix u = basis_;
  double scale = 1.0;
  const Matrix x = call_sb03md(s, u, -Q, scale);
  if (!(scale > 0.0)) throw NumericalError("SB03MD: scale = 0, the solution overflows");
  return (x + x.transpose()) / (2.0 * scale);
}

Matrix SteinSolver::solve_sylvester(const SteinSolver& right, const Matrix& R) const {
  constexpr std::string_view kFn = "SteinSolver::solve_sylvester";
  const Index m = schur_.rows();
  const Index n = right.schur_.rows();
  require_shape(kFn, "R", R, m, n);
  const fint M = to_fint(m, "m");
  const fint N = to_fint(n, "n");
  const fint lda = leading_dim(m);
  const fint ldb = leading_dim(n);
  // SB04PD's minimum LDWORK with both factors given (discrete), and room for its BLAS 3
  // updates of C (the routine's suggested M·N).
  const fint ldwork = to_fint(std::max({Index{1}, m, n, 2 * m}) + m * n, "SB04PD workspace");
  Matrix x = -R;  // SB04PD: F X Gᵀ − X = scale·C, so C = −R gives X = F X Gᵀ + R
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  double scale = 1.0;
  fint info = 0;
  const fint isgn = -1;
  const char dico = 'D';
  const char factored = 'F';
  const char no_transpose = 'N';
  const char transpose = 'T';
  {
    const std::lock_guard lock(fortran_mutex());
    forget_earlier_reports();
    sb04pd_(&dico, &factored, &factored, &no_transpose, &transpose, &isgn, &M, &N, schur_.data(),
            &lda, basis_.data(), &lda, right.schur_.data(), &ldb, right.basis_.data(), &ldb,
            x.data(), &lda, &scale, dwork.data(), &ldwork, &info, kCharLen, kCharLen, kCharLen,
            kCharLen, kCharLen);
  }
  constexpr std::string_view kRoutine = "SB04PD";
  if (info < 0) {
    throw_illegal_argument(kRoutine, info,
                           {"DICO", "FACTA", "FACTB", "TRANA", "TRANB",  "ISGN", "M", "N",
                            "A",    "LDA",   "U",     "LDU",   "B",      "LDB",  "V", "LDV",
                            "C",    "LDC",   "SCALE", "DWORK", "LDWORK", "INFO"});
  }
  if (info == M + N + 1) {
    throw_info(kRoutine, info,
               "F and G have almost reciprocal eigenvalues (λᵢμⱼ ≈ 1): X = F X Gᵀ + R is "
               "singular");
  }
  if (info != 0) throw_info(kRoutine, info, "undocumented error code");
  if (!(scale > 0.0)) throw NumericalError("SB04PD: scale = 0, the solution overflows");
  return x / scale;
}

Matrix solve_stein(const Matrix& F, const Matrix& Q) { return SteinSolver(F).solve(Q); }

}  // namespace ncs::slicot
