// LCM translators: round trips, and malformed messages refused instead of trusted.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "ncs/transport/translators.hpp"

using namespace ncs;
using namespace ncs::transport;

namespace {

SampleHeader header(std::uint64_t k) {
  SampleHeader h;
  h.k = k;
  h.t_ns = static_cast<std::int64_t>(k) * 10'000'000;
  h.flags = kFlagSaturated;
  return h;
}

// Encode and decode through the wire bytes, as a receiver sees them.
template <class Msg>
Msg through_wire(const Msg& in) {
  std::vector<std::uint8_t> buf(static_cast<std::size_t>(in.getEncodedSize()));
  EXPECT_EQ(in.encode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  Msg out;
  EXPECT_EQ(out.decode(buf.data(), 0, static_cast<int>(buf.size())), static_cast<int>(buf.size()));
  return out;
}

}  // namespace

TEST(Translators, SensorRoundTrip) {
  const Vector y{{0.1, -0.2}}, u{{3.0}};
  const auto msg = through_wire(to_wire(SensorSample{header(42), y, u}, 123));
  SensorSample s;
  std::int64_t sent_ns = 0;
  ASSERT_TRUE(from_wire(msg, 2, 1, s, sent_ns));
  EXPECT_EQ(s.header.k, 42u);
  EXPECT_EQ(s.header.t_ns, 420'000'000);
  EXPECT_EQ(s.header.flags, kFlagSaturated);
  EXPECT_EQ(sent_ns, 123);
  EXPECT_EQ(s.y, y);
  EXPECT_EQ(s.u_applied, u);
}

TEST(Translators, EstimateActuationTruthRoundTrip) {
  const Vector x{{1.0, 2.0, 3.0, 4.0}}, u{{-1.5}};
  std::int64_t sent_ns = 0;
  EstimateSample e;
  ASSERT_TRUE(from_wire(through_wire(to_wire(EstimateSample{header(7), x}, 1)), 4, e, sent_ns));
  EXPECT_EQ(e.x_hat, x);
  EXPECT_EQ(sent_ns, 1);
  ActuationSample a;
  ASSERT_TRUE(from_wire(through_wire(to_wire(ActuationSample{header(8), u}, 2)), 1, a, sent_ns));
  EXPECT_EQ(a.u, u);
  EXPECT_EQ(a.header.k, 8u);
  const Vector y{{0.5, -0.5}};
  TruthSample t;
  ASSERT_TRUE(from_wire(through_wire(to_wire(TruthSample{header(9), x, u, y}, 3)), 4, 1, 2, t));
  EXPECT_EQ(t.header.k, 9u);
  EXPECT_EQ(t.x, x);
  EXPECT_EQ(t.u_applied, u);
  EXPECT_EQ(t.y, y);
  EXPECT_FALSE(from_wire(to_wire(TruthSample{header(9), x, u, y}, 3), 4, 1, 3, t));  // 3 outputs
}

TEST(Translators, WrongSizesAreMalformed) {
  const Vector y{{0.1, -0.2}}, u{{3.0}};
  SensorSample s;
  ActuationSample a;
  std::int64_t sent_ns = 0;
  const auto sensor = to_wire(SensorSample{header(1), y, u}, 0);
  EXPECT_FALSE(from_wire(sensor, 3, 1, s, sent_ns));  // a 3-output plant
  EXPECT_FALSE(from_wire(sensor, 2, 2, s, sent_ns));
  EXPECT_FALSE(from_wire(to_wire(ActuationSample{header(1), y}, 0), 1, a, sent_ns));
  auto lying = sensor;
  lying.ny = 5;  // the length field disagrees with the array
  EXPECT_FALSE(from_wire(lying, 5, 1, s, sent_ns));
}

TEST(Translators, NonFiniteValuesAndNegativeIndicesAreMalformed) {
  ActuationSample a;
  EstimateSample e;
  std::int64_t sent_ns = 0;
  EXPECT_FALSE(
      from_wire(to_wire(ActuationSample{header(1), Vector{{std::nan("")}}}, 0), 1, a, sent_ns));
  EXPECT_FALSE(
      from_wire(to_wire(EstimateSample{header(1), Vector{{INFINITY, 0.0}}}, 0), 2, e, sent_ns));
  auto neg = to_wire(ActuationSample{header(1), Vector{{1.0}}}, 0);
  neg.k = -3;
  EXPECT_FALSE(from_wire(neg, 1, a, sent_ns));
}

TEST(Translators, FilterStepRoundTripsAndRefusesWrongSizesAndNaNEstimates) {
  FilterStep in{header(11), false, Vector{{1.0, 2.0}}, Vector{{1.5, 2.5}},
                std::numeric_limits<double>::infinity()};
  FilterStep out;
  ASSERT_TRUE(from_wire(through_wire(to_wire(in, 4)), 2, out));
  EXPECT_EQ(out.header.k, 11u);
  EXPECT_FALSE(out.measured);
  EXPECT_EQ(out.x_prior, in.x_prior);
  EXPECT_EQ(out.x_post, in.x_post);
  EXPECT_TRUE(std::isinf(out.trace_P_prior));  // a diverged filter is reported, not refused
  EXPECT_FALSE(from_wire(to_wire(in, 4), 3, out));
  in.x_post(1) = std::nan("");
  EXPECT_FALSE(from_wire(to_wire(in, 4), 2, out));
}

TEST(Translators, ResidualCarriesEveryDetector) {
  ResidualReport in{
      header(5), 2.5, Vector{{0.1, -0.2}}, {{"chi2", 2.5, 9.21, false}, {"cusum", 6.0, 5.8, true}}};
  const auto m = through_wire(to_residual(in, 9));
  ASSERT_EQ(m.ndet, 2);
  EXPECT_EQ(m.detector[1], "cusum");
  EXPECT_TRUE(m.alarm[1]);
  EXPECT_DOUBLE_EQ(m.threshold[0], 9.21);
  EXPECT_DOUBLE_EQ(m.z, 2.5);
  ResidualReport out;
  ASSERT_TRUE(from_wire(m, 2, out));
  EXPECT_EQ(out.r, in.r);
  ASSERT_EQ(out.detectors.size(), 2u);
  EXPECT_EQ(out.detectors[1].name, "cusum");
  EXPECT_TRUE(out.any_alarm());
}

TEST(Translators, ResidualWhoseArraysDisagreeIsMalformed) {
  ResidualReport in{header(5), 2.5, Vector{{0.1, -0.2}}, {{"chi2", 2.5, 9.21, false}}};
  ResidualReport out;
  auto m = to_residual(in, 9);
  m.alarm.push_back(true);  // one alarm more than detectors
  EXPECT_FALSE(from_wire(m, 2, out));
  m = to_residual(in, 9);
  EXPECT_FALSE(from_wire(m, 3, out));  // a residual of the wrong size
  m.ndet = -1;
  EXPECT_FALSE(from_wire(m, 2, out));
  in.r.resize(0);
  in.z = std::nan("");  // a tick's report: no innovation
  ASSERT_TRUE(from_wire(to_residual(in, 9), 2, out));
  EXPECT_EQ(out.r.size(), 0);
}
