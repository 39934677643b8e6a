// The virtual-time loop allocates nothing per sample once warm: every heap allocation of
// the process is counted at malloc (Eigen allocates there, not through operator new), and
// a run of 2N samples may allocate no more than one of N, bar a few.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <string>

#include "ncs/core/system_design.hpp"
#include "ncs/launch/simulation.hpp"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define NCS_ALLOCATIONS_UNCOUNTED 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define NCS_ALLOCATIONS_UNCOUNTED 1
#endif

namespace {
std::atomic<long> g_allocations{0};
}

#ifndef NCS_ALLOCATIONS_UNCOUNTED
// glibc lets a program replace malloc; these forward to glibc's own allocator, so free()
// stays glibc's. ASan owns malloc itself, so its build counts nothing and skips.
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t n, std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, n);
}
#endif

using namespace ncs;

namespace {

// Past the recorder's window of rows (4096 samples).
constexpr long kSamples = 5000;
// The recorder's rows outlive a run (a thread's spare ring), and a slot's vectors are
// sized when its sample arrives: eight laps of the ring leave 4096 · 0.2⁸ ≈ 0.001 slots
// unfilled at the scenarios' 20 % loss.
constexpr long kWarmUpSamples = 8 * 4096;

long allocations_of_a_run(const Scenario& s, const SystemDesign& d, long samples) {
  Scenario run = s;
  run.duration_s = static_cast<double>(samples) * s.plant.Ts;
  // An attack lasts to the run's end, so that its samples are more in the longer run too
  // (a window inside both would hide an allocation per attacked sample).
  if (run.attack) run.attack->duration_s = run.duration_s - run.attack->start_s;
  SimulationOptions opt;
  opt.seed = 3;
  opt.summaries = false;  // the summary's JSON grows with what it reports, not per sample
  const long before = g_allocations.load();
  const auto r = simulate(run, d, opt);
  const long after = g_allocations.load();
  EXPECT_EQ(r.score.samples, static_cast<std::uint64_t>(samples));
  return after - before;
}

class LoopAllocations : public ::testing::TestWithParam<std::string> {};

TEST_P(LoopAllocations, NoneOncePerSampleStorageIsWarm) {
#ifdef NCS_ALLOCATIONS_UNCOUNTED
  GTEST_SKIP() << "AddressSanitizer replaces malloc: allocations are counted only without it";
#endif
  const Scenario s = load_scenario_file(std::string(NCS_SOURCE_DIR) + "/scenarios/" + GetParam());
  const SystemDesign d = design_system(s);
  // The first run of a process also fills what lives for the process (statics, caches,
  // the recorder's rows). A counter that does not count would pass what follows: that run
  // must show up in it.
  ASSERT_GT(allocations_of_a_run(s, d, kWarmUpSamples), 0) << "malloc is not counted";
  const long once = allocations_of_a_run(s, d, kSamples);
  const long twice = allocations_of_a_run(s, d, 2 * kSamples);
  EXPECT_LE(twice - once, 16) << GetParam() << ": " << once << " allocations in " << kSamples
                              << " samples, " << twice << " in " << 2 * kSamples;
}

// The steady filter, the time-varying one under loss, an attacker with a shadow filter
// that shapes its residual, a DoS (reports without an innovation), the watermark's
// detector, and impaired links.
INSTANTIATE_TEST_SUITE_P(Scenarios, LoopAllocations,
                         ::testing::Values("cart_pole.toml", "cart_pole_sensor_loss.toml",
                                           "attacks/cart_pole_takeover_chi2.toml",
                                           "attacks/cart_pole_dos.toml",
                                           "attacks/qt_pminus_nominal_watermark.toml",
                                           "attacks/qt_pminus_nominal_impaired.toml"),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string name = p.param.substr(p.param.rfind('/') + 1);
                           name = name.substr(0, name.find('.'));
                           return name;
                         });

}  // namespace
