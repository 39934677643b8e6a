// DdsSampleChannel over Cyclone DDS inside a private network namespace: round trip of each
// sample kind, malformed samples counted, deadline misses counted, QoS choices in effect.
// Two participants in one process stand for two processes (ignore-local is per participant).
#include <dds/ddsi/ddsi_serdata.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "ncs.h"  // idlc's output for msgs/ncs.idl
#include "ncs/dds/config.hpp"
#include "ncs/dds/discovery.hpp"
#include "ncs/dds/participant.hpp"
#include "ncs/dds/sample_channel.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/netns.hpp"

using namespace ncs;
using namespace ncs::dds;
using transport::EventLoop;
using transport::header_of;
using transport::LinkMessage;
using transport::monotonic_ns;
using transport::vectors_of;

namespace {

constexpr std::int64_t kMs = 1'000'000;        // [ns]
constexpr std::int64_t kGuardNs = 5000 * kMs;  // a test that waits this long has failed
constexpr SampleShape kShape{2, 1, 2};         // n, m, p

LinkConfig dds_link(const std::string& name, const std::string& topic) {
  LinkConfig l;
  l.name = name;
  l.transport = "dds";
  l.dds.topic = topic;
  l.dds.reliability = name == "events" ? "reliable" : "best_effort";
  return l;
}

SampleHeader header(std::uint64_t k) { return {k, static_cast<std::int64_t>(k) * 10 * kMs, 5}; }
LinkMessage sensor(std::uint64_t k, Vector y, Vector u_applied) {
  return {SensorSample{header(k), std::move(y), std::move(u_applied)}, monotonic_ns()};
}
LinkMessage estimate(std::uint64_t k, Vector x_hat) {
  return {EstimateSample{header(k), std::move(x_hat)}, monotonic_ns()};
}
LinkMessage actuation(std::uint64_t k, Vector u) {
  return {ActuationSample{header(k), std::move(u)}, monotonic_ns()};
}

Vector vec(std::initializer_list<double> v) {
  Vector out(static_cast<Eigen::Index>(v.size()));
  Eigen::Index i = 0;
  for (double x : v) out(i++) = x;
  return out;
}

// Blocks, on a waitset, until `status` is raised on `entity` (e.g. offered-incompatible-QoS).
bool wait_status(dds_entity_t entity, std::uint32_t status, std::int64_t timeout_ns) {
  check(dds_set_status_mask(entity, status), "dds_set_status_mask(test)");
  Entity ws(dds_create_waitset(check(dds_get_participant(entity), "dds_get_participant")),
            "dds_create_waitset(test)");
  check(dds_waitset_attach(ws.get(), entity, 0), "dds_waitset_attach(test)");
  std::uint32_t raised = 0;
  const std::int64_t end = monotonic_ns() + timeout_ns;
  while (monotonic_ns() < end) {
    check(dds_read_status(entity, &raised, status), "dds_read_status(test)");
    if (raised != 0) break;
    check(dds_waitset_wait(ws.get(), nullptr, 0, end - monotonic_ns()), "dds_waitset_wait(test)");
  }
  check(dds_waitset_detach(ws.get(), entity), "dds_waitset_detach(test)");
  return raised != 0;
}

// Every test runs in its own process (gtest_discover_tests), first leaves the host's network
// namespace, then creates the loop before any Cyclone thread exists.
class DdsChannelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root: DDS tests run only inside a private network namespace";
    if (!transport::can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here (needs CAP_SYS_ADMIN)";
    transport::enter_private_network_namespace();
    loop_ = std::make_unique<EventLoop>();
    domain_ = Domain::open(0, network_from_environment());
    publisher_ = std::make_shared<Participant>(domain_);
    subscriber_ = std::make_shared<Participant>(domain_);
    loop_->add_timer_at(monotonic_ns() + kGuardNs, [this] {
      guard_fired_ = true;
      loop_->stop();
    });
  }
  void TearDown() override {
    EXPECT_FALSE(guard_fired_) << "the test waited " << kGuardNs / kMs << " ms and gave up";
  }

  // A connected writer end and reader end of `l`, discovery complete.
  std::pair<std::unique_ptr<DdsSampleChannel>, std::unique_ptr<DdsSampleChannel>> pair(
      const LinkConfig& writer_link, const LinkConfig& reader_link, SampleKind kind,
      std::vector<LinkMessage>& received) {
    auto w = std::make_unique<DdsSampleChannel>(publisher_, writer_link, kind, kShape, *loop_);
    auto r = std::make_unique<DdsSampleChannel>(subscriber_, reader_link, kind, kShape, *loop_);
    r->subscribe([&received](const LinkMessage& m) { received.push_back(m); });
    EXPECT_TRUE(w->wait_for_peers(1, kGuardNs)) << w->topic_name();
    EXPECT_TRUE(r->wait_for_peers(1, kGuardNs)) << r->topic_name();
    return {std::move(w), std::move(r)};
  }

  std::unique_ptr<EventLoop> loop_;
  std::shared_ptr<Domain> domain_;
  std::shared_ptr<Participant> publisher_, subscriber_;
  bool guard_fired_ = false;
};

}  // namespace

TEST_F(DdsChannelTest, ConfigurationUsesTheNamespacesMulticastLoopback) {
  const NetworkConfig net = network_from_environment();
  EXPECT_EQ(net.interface, "lo");
  EXPECT_TRUE(net.multicast);
  EXPECT_TRUE(in_private_network_namespace());
  EXPECT_NE(domain_->config_xml().find("name=\"lo\""), std::string::npos);
}

TEST_F(DdsChannelTest, EachSampleKindRoundTripsWithItsValuesIntact) {
  struct Case {
    SampleKind kind;
    const char* name;
    LinkMessage sent;
  };
  const double tiny = std::numeric_limits<double>::denorm_min();
  const std::vector<Case> cases = {
      {SampleKind::kSensor, "sensor", sensor(7, vec({0.25, -1.5e300}), vec({3.0}))},
      {SampleKind::kEstimate, "estimate", estimate(8, vec({tiny, -0.0}))},
      {SampleKind::kActuation, "actuation", actuation(9, vec({-20.0 / 3.0}))},
  };
  for (const auto& c : cases) {
    std::vector<LinkMessage> received;
    auto [w, r] = pair(dds_link(c.name, std::string("rt_") + c.name),
                       dds_link(c.name, std::string("rt_") + c.name), c.kind, received);
    loop_->add_timer_at(monotonic_ns(), [&, &wr = w] { EXPECT_TRUE(wr->send(c.sent)); });
    const auto poll = loop_->add_periodic(monotonic_ns(), kMs, [&](std::uint64_t) {
      if (!received.empty()) loop_->stop();
    });
    loop_->run();
    loop_->cancel(poll);
    ASSERT_EQ(received.size(), 1u) << c.name;
    const LinkMessage& got = received[0];
    ASSERT_EQ(got.sample.index(), c.sent.sample.index());
    EXPECT_EQ(header_of(got.sample).k, header_of(c.sent.sample).k);
    EXPECT_EQ(header_of(got.sample).t_ns, header_of(c.sent.sample).t_ns);
    EXPECT_EQ(header_of(got.sample).flags, header_of(c.sent.sample).flags);
    EXPECT_EQ(got.sent_ns, c.sent.sent_ns);
    const auto got_vectors = vectors_of(got.sample), sent_vectors = vectors_of(c.sent.sample);
    const Vector &got_first = *got_vectors.first, &sent_first = *sent_vectors.first;
    ASSERT_EQ(got_first.size(), sent_first.size());
    for (Eigen::Index i = 0; i < got_first.size(); ++i) {
      EXPECT_EQ(got_first(i), sent_first(i)) << c.name << " element " << i;
      EXPECT_EQ(std::signbit(got_first(i)), std::signbit(sent_first(i)));
    }
    ASSERT_EQ(got_vectors.second == nullptr, sent_vectors.second == nullptr);
    if (got_vectors.second) {
      EXPECT_EQ(*got_vectors.second, *sent_vectors.second);
    }
    const DdsChannelCounters rc = r->counters(), wc = w->counters();
    EXPECT_EQ(wc.published, 1u);
    EXPECT_EQ(rc.received, 1u);
    EXPECT_EQ(rc.delivered, 1u);
    EXPECT_EQ(rc.malformed, 0u);
    EXPECT_EQ(r->writer(), 0) << "a receiving end holds no writer";
  }
}

TEST_F(DdsChannelTest, MalformedSamplesAreCountedAndNeverReachTheHandler) {
  std::vector<LinkMessage> received;
  // Reliable, so every sample arrives and the count is exact.
  LinkConfig l = dds_link("sensor", "malformed_sensor");
  l.dds.reliability = "reliable";
  l.dds.history_depth = 16;
  auto [w, r] = pair(l, l, SampleKind::kSensor, received);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<LinkMessage> bad = {
      sensor(1, vec({1.0, 2.0, 3.0}), vec({0.0})),  // three outputs, p = 2
      sensor(2, vec({1.0, nan}), vec({0.0})),       // NaN
      sensor(3, vec({1.0, 2.0}), vec({inf})),       // inf in u_applied
      sensor(4, vec({1.0, 2.0}), Vector{}),         // u_applied missing
  };
  LinkMessage negative_t = sensor(5, vec({1.0, 2.0}), vec({0.0}));
  header_of(negative_t.sample).t_ns = -1;
  bad.push_back(negative_t);
  loop_->add_timer_at(monotonic_ns(), [&, &wr = w] {
    for (const auto& s : bad) EXPECT_TRUE(wr->send(s));
    EXPECT_TRUE(wr->send(sensor(42, vec({1.0, 2.0}), vec({0.5}))));
  });
  const auto poll = loop_->add_periodic(monotonic_ns(), kMs, [&, &rr = r](std::uint64_t) {
    if (rr->counters().received >= 6) loop_->stop();
  });
  loop_->run();
  loop_->cancel(poll);
  ASSERT_EQ(received.size(), 1u);
  EXPECT_EQ(header_of(received[0].sample).k, 42u);
  const DdsChannelCounters c = r->counters();
  EXPECT_EQ(c.received, 6u);
  EXPECT_EQ(c.malformed, 5u);
  EXPECT_EQ(r->rejected(), 5u);
  transport::Counters out;
  r->append_counters("link.sensor.", out);
  EXPECT_NE(std::find(out.begin(), out.end(),
                      std::pair<std::string, std::int64_t>{"link.sensor.malformed", 5}),
            out.end());
}

TEST_F(DdsChannelTest, MissedDeadlinesAreCountedOnBothEnds) {
  std::vector<LinkMessage> received;
  LinkConfig l = dds_link("actuation", "deadline_actuation");
  l.dds.deadline_s = 0.02;
  auto [w, r] = pair(l, l, SampleKind::kActuation, received);
  std::uint64_t reported = 0;
  r->on_deadline_missed([&](std::uint64_t total) {
    reported = total;
    if (total >= 3) loop_->stop();
  });
  // One sample, then silence: the reader's 20 ms deadline lapses again and again.
  loop_->add_timer_at(monotonic_ns(),
                      [&, &wr = w] { EXPECT_TRUE(wr->send(actuation(1, vec({0.1})))); });
  loop_->run();
  EXPECT_EQ(received.size(), 1u);
  EXPECT_GE(reported, 3u);
  EXPECT_GE(r->counters().deadline_missed, 3u);
  EXPECT_GE(w->counters().offered_deadline_missed, 1u);

  // Without a deadline nothing is counted over the same silence.
  std::vector<LinkMessage> received2;
  auto [w2, r2] = pair(dds_link("actuation", "no_deadline"), dds_link("actuation", "no_deadline"),
                       SampleKind::kActuation, received2);
  std::uint64_t reported2 = 0;
  r2->on_deadline_missed([&](std::uint64_t total) { reported2 = total; });
  r->on_deadline_missed([&](std::uint64_t total) {
    if (total >= reported + 3) loop_->stop();  // the first link's clock times the silence
  });
  loop_->add_timer_at(monotonic_ns(),
                      [&, &wr = w2] { EXPECT_TRUE(wr->send(actuation(1, vec({0.1})))); });
  loop_->run();
  EXPECT_EQ(reported2, 0u);
  EXPECT_EQ(r2->counters().deadline_missed, 0u);
}

TEST_F(DdsChannelTest, IncompatibleReliabilityDoesNotMatch) {
  // A best-effort writer cannot serve a reader that requests reliable: DDS refuses the match
  // and says so on both ends.
  LinkConfig offered = dds_link("sensor", "qos_reliability");
  LinkConfig requested = offered;
  requested.dds.reliability = "reliable";
  DdsSampleChannel w(publisher_, offered, SampleKind::kSensor, kShape, *loop_);
  DdsSampleChannel r(subscriber_, requested, SampleKind::kSensor, kShape, *loop_);
  r.subscribe([](const LinkMessage&) {});
  ASSERT_TRUE(wait_status(w.writer(), DDS_OFFERED_INCOMPATIBLE_QOS_STATUS, kGuardNs));
  dds_offered_incompatible_qos_status_t st{};
  check(dds_get_offered_incompatible_qos_status(w.writer(), &st), "status");
  EXPECT_EQ(st.last_policy_id, static_cast<uint32_t>(DDS_RELIABILITY_QOS_POLICY_ID));
  EXPECT_EQ(w.peers(), 0u);
  EXPECT_EQ(r.peers(), 0u);
}

TEST_F(DdsChannelTest, AWriterAnnouncingXcdr2DoesNotMatchALoopReader) {
  // The loop's endpoints are XCDR1 only (endpoint_qos): a writer announcing XCDR2 as its
  // data representation is refused, on both ends.
  const LinkConfig l = dds_link("sensor", "xcdr2_writer");
  DdsSampleChannel r(subscriber_, l, SampleKind::kSensor, kShape, *loop_);
  r.subscribe([](const LinkMessage&) {});
  Entity topic(dds_create_topic(publisher_->get(), &ncs_dds_SensorSample_desc, "xcdr2_writer",
                                nullptr, nullptr),
               "dds_create_topic(test)");
  const QosPtr qos = endpoint_qos(link_qos(l));
  const dds_data_representation_id_t xcdr2[] = {DDS_DATA_REPRESENTATION_XCDR2};
  dds_qset_data_representation(qos.get(), 1, xcdr2);
  Entity writer(dds_create_writer(publisher_->get(), topic.get(), qos.get(), nullptr),
                "dds_create_writer(test)");
  ASSERT_TRUE(wait_status(writer.get(), DDS_OFFERED_INCOMPATIBLE_QOS_STATUS, kGuardNs));
  dds_offered_incompatible_qos_status_t st{};
  check(dds_get_offered_incompatible_qos_status(writer.get(), &st), "status");
  EXPECT_EQ(st.last_policy_id, static_cast<uint32_t>(DDS_DATA_REPRESENTATION_QOS_POLICY_ID));
  EXPECT_EQ(r.peers(), 0u);
}

TEST_F(DdsChannelTest, KnownIssueALoopReadersDeserializerStillTakesXcdr2) {
  // The XCDR1-only QoS is no filter on what arrives. A reader's sertype, the one Cyclone
  // 0.10.2's receive path hands every DATA payload of a matched writer to (remote_make_sample
  // -> ddsi_serdata_from_ser), takes an XCDR2 encapsulation of these final types whatever
  // the reader's data representation, so a writer that announces XCDR1 (or nothing: the
  // default) and sends XCDR2 reaches the XCDR2 normalizer, whose bounds check for 8-byte
  // members is short (docs/fuzzing.md, "Findings"). When this test fails, Cyclone refuses
  // such a payload: update docs/fuzzing.md.
  const LinkConfig l = dds_link("sensor", "xcdr2_payload");
  DdsSampleChannel w(publisher_, l, SampleKind::kSensor, kShape, *loop_);
  Entity topic(dds_create_topic(subscriber_->get(), &ncs_dds_SensorSample_desc, "xcdr2_payload",
                                nullptr, nullptr),
               "dds_create_topic(test)");
  const QosPtr qos = endpoint_qos(link_qos(l));  // what DdsSampleChannel's reader gets
  Entity reader(dds_create_reader(subscriber_->get(), topic.get(), qos.get(), nullptr),
                "dds_create_reader(test)");
  ASSERT_TRUE(w.wait_for_peers(1, kGuardNs));
  // An ordinary sample (best effort: sent until one arrives), taken serialized, for the
  // reader's sertype.
  ddsi_serdata* taken = nullptr;
  dds_sample_info_t info{};
  const std::int64_t end = monotonic_ns() + kGuardNs;
  for (std::uint64_t k = 1; monotonic_ns() < end; ++k) {
    ASSERT_TRUE(w.send(sensor(k, vec({1.0, 2.0}), vec({0.5}))));
    ::usleep(10'000);
    if (dds_takecdr(reader.get(), &taken, 1, &info, 0) == 1) break;
  }
  ASSERT_NE(taken, nullptr) << "the ordinary sample never arrived";
  const ddsi_sertype* type = taken->type;

  // A well-formed XCDR2 little-endian SensorSample: 8-byte members aligned to 4, so sent_ns
  // sits at 20 (XCDR1: 24).
  std::vector<unsigned char> payload = {0x00, 0x07, 0x00, 0x00};  // CDR2_LE, no padding
  const auto put = [&payload](const void* v, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(v);
    payload.insert(payload.end(), b, b + n);  // this host is little-endian (x86-64)
  };
  const std::int64_t k = 3, t_ns = 30 * kMs, sent_ns = 123456789;
  const std::uint32_t flags = 5, two = 2, one = 1;
  const double y[] = {1.0, 2.0}, u[] = {0.5};
  put(&k, 8), put(&t_ns, 8), put(&flags, 4), put(&sent_ns, 8);
  put(&two, 4), put(y, sizeof y), put(&one, 4), put(u, sizeof u);
  ASSERT_EQ(payload.size(), 4u + 60u);
  ddsrt_iovec_t iov{payload.data(), payload.size()};
  ddsi_serdata* xcdr2 = ddsi_serdata_from_ser_iov(type, SDK_DATA, 1, &iov, payload.size());
  ASSERT_NE(xcdr2, nullptr) << "Cyclone refused the XCDR2 payload for an XCDR1-only reader";
  ncs_dds_SensorSample got{};
  EXPECT_TRUE(ddsi_serdata_to_sample(xcdr2, &got, nullptr, nullptr));
  EXPECT_EQ(got.k, k);
  EXPECT_EQ(got.sent_ns, sent_ns);
  ASSERT_EQ(got.y._length, 2u);
  EXPECT_EQ(got.y._buffer[1], 2.0);
  dds_sample_free(&got, &ncs_dds_SensorSample_desc, DDS_FREE_CONTENTS);
  ddsi_serdata_unref(xcdr2);
  ddsi_serdata_unref(taken);
}

TEST_F(DdsChannelTest, HistoryDepthDecidesWhatABacklogKeeps) {
  // Reliable, so dds_wait_for_acks proves the reader holds all it will get before the loop
  // takes: keep-last-1 hands on the newest of five (and counts four superseded), keep-last-8
  // all five.
  for (const int depth : {1, 8}) {
    LinkConfig l = dds_link("sensor", "depth_" + std::to_string(depth));
    l.dds.reliability = "reliable";
    l.dds.history_depth = depth;
    std::vector<LinkMessage> received;
    auto [w, r] = pair(l, l, SampleKind::kSensor, received);
    for (std::uint64_t k = 1; k <= 5; ++k)
      ASSERT_TRUE(w->send(sensor(k, vec({1.0, 2.0}), vec({0.0}))));
    check(dds_wait_for_acks(w->writer(), kGuardNs), "dds_wait_for_acks");
    loop_->run_until(monotonic_ns());  // the eventfd is readable: one dispatch takes them all
    const std::vector<std::uint64_t> want =
        depth == 1 ? std::vector<std::uint64_t>{5} : std::vector<std::uint64_t>{1, 2, 3, 4, 5};
    std::vector<std::uint64_t> got;
    for (const auto& m : received) got.push_back(header_of(m.sample).k);
    EXPECT_EQ(got, want) << "depth " << depth;
    // What KEEP_LAST left out is counted: 5 = delivered + superseded.
    EXPECT_EQ(r->counters().delivered, want.size());
    EXPECT_EQ(r->counters().superseded, 5 - want.size());
  }
}

TEST_F(DdsChannelTest, PartitionsSeparateEndpointsOnOneTopic) {
  LinkConfig a = dds_link("estimate", "partitioned");
  a.dds.partition = "run_a";
  LinkConfig b = a;
  b.dds.partition = "run_b";
  DdsSampleChannel w(publisher_, a, SampleKind::kEstimate, kShape, *loop_);
  // Announced before reader_a, so once reader_a has matched, reader_b's announcement (same
  // participant, same reliable discovery stream) has been processed too.
  DdsSampleChannel reader_b(subscriber_, b, SampleKind::kEstimate, kShape, *loop_);
  reader_b.subscribe([](const LinkMessage&) {});
  DdsSampleChannel reader_a(subscriber_, a, SampleKind::kEstimate, kShape, *loop_);
  reader_a.subscribe([](const LinkMessage&) {});
  ASSERT_TRUE(w.wait_for_peers(1, kGuardNs));
  ASSERT_TRUE(reader_a.wait_for_peers(1, kGuardNs));
  EXPECT_EQ(w.peers(), 1u);
  EXPECT_EQ(reader_b.peers(), 0u);
}

TEST_F(DdsChannelTest, DiscoveryWaitNamesTheTopicWithoutPeers) {
  const auto lonely = std::make_unique<DdsSampleChannel>(
      publisher_, dds_link("sensor", "nobody_reads_this"), SampleKind::kSensor, kShape, *loop_);
  try {
    wait_for_discovery(200 * kMs);
    ADD_FAILURE() << "no reader exists, the wait must time out";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nobody_reads_this (no reader)"), std::string::npos)
        << e.what();
  }
}
