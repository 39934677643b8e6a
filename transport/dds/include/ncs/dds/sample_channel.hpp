// SampleChannel over Cyclone DDS: one keyless topic per link (types in msgs/ncs.idl), QoS
// from the scenario, received data signalled to the EventLoop through an eventfd.
#pragma once

#include <dds/dds.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "ncs/dds/entity.hpp"
#include "ncs/dds/participant.hpp"
#include "ncs/dds/qos.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/sample_channel.hpp"

namespace ncs::dds {

using transport::SampleKind;
using transport::SampleShape;

/// What a DDS channel counted since it was opened.
struct DdsChannelCounters {
  std::uint64_t published = 0;
  std::uint64_t publish_failures = 0;  ///< dds_write refused the sample
  std::uint64_t received = 0;          ///< valid samples taken from the reader
  std::uint64_t delivered = 0;         ///< well-formed, handed to the handlers
  std::uint64_t malformed = 0;         ///< wrong sizes, NaN/inf, negative k or t_ns
  /// Well-formed but older than the newest history_depth samples of one backlog: KEEP_LAST
  /// drops them by design; counted so the sender's count always adds up.
  std::uint64_t superseded = 0;
  std::uint64_t not_alive_notices = 0;        ///< instance-state changes (a writer went away)
  std::uint64_t deadline_missed = 0;          ///< requested-deadline-missed total (reader)
  std::uint64_t offered_deadline_missed = 0;  ///< offered-deadline-missed total (writer)
  std::uint64_t sample_lost = 0;              ///< sample-lost total (gaps the reader saw)
  std::uint64_t sample_rejected = 0;          ///< sample-rejected total (resource limits)
};

/// One end of a link. The writer exists from construction, so peers discover it before the
/// run starts; subscribe() creates the reader and drops that writer (a loop link's receiver
/// never sends; a later send() makes a new one). Single-threaded like the EventLoop it uses;
/// only the Cyclone listener runs on Cyclone's thread, and it only writes the eventfd.
class DdsSampleChannel final : public transport::SampleChannel {
 public:
  /// The reader keeps at least this many samples, so a backlog beyond history_depth is
  /// counted as superseded rather than overwritten unseen.
  static constexpr int kReaderBacklog = 64;

  /// `topic` empty: link.dds.topic (empty too: ncs_<link>). Throws DdsError naming the topic when
  /// an entity cannot be created.
  DdsSampleChannel(std::shared_ptr<Participant> participant, const LinkConfig& link,
                   SampleKind kind, SampleShape shape, transport::EventLoop& loop,
                   std::string topic = {});
  ~DdsSampleChannel() override;
  DdsSampleChannel(const DdsSampleChannel&) = delete;
  DdsSampleChannel& operator=(const DdsSampleChannel&) = delete;

  [[nodiscard]] SampleKind kind() const override { return kind_; }
  bool send(const transport::LinkMessage& message) override;
  void subscribe(Handler handler) override;
  [[nodiscard]] std::size_t wire_bytes(const transport::LinkSample& sample) const override;
  [[nodiscard]] std::uint64_t rejected() const override { return counters_.malformed; }
  /// malformed, publish_failures, deadline_missed, offered_deadline_missed, sample_lost,
  /// sample_rejected, superseded, not_alive_notices, signal_failures.
  void append_counters(const std::string& prefix, transport::Counters& out) const override;

  /// Called in the event loop with the requested-deadline-missed total whenever it grows.
  void on_deadline_missed(std::function<void(std::uint64_t total)> handler);
  void notify_deadline_missed(std::function<void()> handler) override {
    on_deadline_missed([h = std::move(handler)](std::uint64_t) { h(); });
  }

  /// Waits until this end sees `count` peers: matched writers once subscribed, otherwise
  /// matched readers. Returns false on timeout [ns].
  bool wait_for_peers(std::uint32_t count, std::int64_t timeout_ns);
  [[nodiscard]] std::uint32_t peers() const;

  [[nodiscard]] DdsChannelCounters counters() const;
  [[nodiscard]] const std::string& topic_name() const { return topic_name_; }
  [[nodiscard]] const LinkQos& qos() const { return qos_; }
  [[nodiscard]] dds_entity_t writer() const { return writer_.get(); }
  [[nodiscard]] dds_entity_t reader() const { return reader_.get(); }
  [[nodiscard]] bool subscribed() const { return reader_.valid(); }

 private:
  static void on_data_available(dds_entity_t reader, void* self);
  static void on_requested_deadline_missed(dds_entity_t reader,
                                           dds_requested_deadline_missed_status_t status,
                                           void* self);
  void signal() noexcept;
  void make_writer();
  void drain();
  void take_all();

  std::shared_ptr<Participant> participant_;
  transport::EventLoop& loop_;
  std::string link_name_;
  SampleKind kind_;
  SampleShape shape_;
  LinkQos qos_;
  std::string topic_name_;
  std::string what_;  // "topic NAME (link L)", for messages
  Entity topic_;
  Entity writer_;
  Entity reader_;
  transport::FileDescriptor eventfd_;
  std::vector<Handler> handlers_;
  std::function<void(std::uint64_t)> deadline_handler_;
  std::atomic<std::uint64_t> deadline_total_{0};  // written by the listener
  std::atomic<std::uint64_t> signal_failures_{0};
  std::uint64_t deadline_reported_ = 0;
  mutable DdsChannelCounters counters_;
  std::vector<transport::LinkMessage> pending_;  // one take's well-formed samples, reused
};

/// A received DDS sample checked and converted into `out`, as a channel's reader does with
/// each sample it takes: `sample` points to the IDL struct of `kind` (msgs/ncs.idl:
/// ncs_dds_SensorSample, ncs_dds_EstimateSample, ncs_dds_ActuationSample). False, with `out`
/// unspecified, for a negative k or t_ns, a sequence of another length than `shape` gives
/// the kind, or a NaN or ±inf element. Pure: no channel, no domain (the fuzz target's entry).
bool sample_from_dds(SampleKind kind, SampleShape shape, const void* sample,
                     transport::LinkMessage& out);

/// The DDS topic for open_sample_channel()'s `channel_override`, an LCM channel name: none
/// or the link's own channel is the link's topic; the link's channel plus a suffix (the
/// attacker's NCS_SENSOR_UPSTREAM) is the topic plus that suffix in lower case
/// (ncs_sensor_upstream); any other name is used as it is.
std::string topic_for(const LinkConfig& link, const std::string& channel_override);

/// Bytes one `kind` sample with vectors of sizes a and b occupies on the wire (payload and
/// its RTPS framing), for a link's bandwidth cap.
std::size_t dds_wire_bytes(transport::SampleKind kind, std::size_t a, std::size_t b);

/// open_sample_channel()'s "dds" branch: the process participant of link.dds.domain_id,
/// on topic_for(link, channel_override). Throws std::runtime_error naming the link.
std::unique_ptr<DdsSampleChannel> open_dds_sample_channel(const LinkConfig& link, SampleKind kind,
                                                          SampleShape shape,
                                                          transport::EventLoop& loop,
                                                          const std::string& channel_override = {});

/// Blocks until every open DDS channel of this process sees at least one peer (see
/// DdsSampleChannel::wait_for_peers), up to `timeout_ns` [ns] in all. Call after every
/// channel is open and subscribed, before reporting ready. Throws std::runtime_error naming
/// the topics still without a peer.
void wait_for_discovery(std::int64_t timeout_ns);

}  // namespace ncs::dds
