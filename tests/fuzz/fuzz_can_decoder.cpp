// Fuzz target can_decoder: a stream of CAN / CAN FD frames into the receiving end of one
// loop link (ncs::can::Decoder, the public decode API the SocketCAN channel uses), with the
// link's protection: none, E2E (CRC-8, alive counter) or SecOC (AES-CMAC, freshness).
//
// Input: byte 0 picks the link (can_layouts.hpp), then frames, each [A][B][data]: id =
// base_id + A % 20 - 2 (ids just outside the block too), B bit 7 = FD, length = B's low
// bits mapped onto the lengths SocketCAN delivers (0..8 classic; 0..8, 12, ..., 64 FD),
// then that many data bytes (zeros once the input runs out).
//
// Properties: accept() never crashes or throws; every completed sample has the layout's
// sizes, finite values and t_ns = k * Ts; encoding it again and decoding that with a fresh
// receiver gives the same values, flags and SEQ (the codec loses nothing it accepted).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "can_layouts.hpp"
#include "fuzz_check.hpp"

namespace {

using ncs::can::Decoder;
using ncs::can::Encoder;
using ncs::can::Frame;
using ncs::can::FrameVerdict;

constexpr std::array<std::uint8_t, 16> kFdLengths = {0, 1,  2,  3,  4,  5,  6,  7,
                                                     8, 12, 16, 20, 24, 32, 48, 64};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void check_sample(const ncs::fuzz::CanFuzzLink& link, const Decoder& decoder,
                  std::int64_t period_ns) {
  const auto& layout = link.layout;
  const auto& message = decoder.sample();
  const auto& header = ncs::transport::header_of(message.sample);
  const auto vectors = ncs::transport::vectors_of(message.sample);
  NCS_FUZZ_CHECK(ncs::transport::kind_of(message.sample) == layout.kind());
  NCS_FUZZ_CHECK(vectors.first->size() == layout.elements_a());
  NCS_FUZZ_CHECK((vectors.second ? vectors.second->size() : 0) == layout.elements_b());
  for (int i = 0; i < vectors.first->size(); ++i)
    NCS_FUZZ_CHECK(std::isfinite((*vectors.first)(i)));
  if (vectors.second)
    for (int i = 0; i < vectors.second->size(); ++i)
      NCS_FUZZ_CHECK(std::isfinite((*vectors.second)(i)));
  NCS_FUZZ_CHECK(header.t_ns == static_cast<std::int64_t>(header.k) * period_ns);

  // A fresh receiver rebuilds k from SEQ alone, so SecOC's full-freshness MAC only
  // verifies again for k < 256; no protection and E2E round-trip at any k.
  if (layout.config().protection == ncs::CanProtection::kSecoc && header.k >= 256) return;
  Encoder encoder(layout, link.key);
  const std::vector<Frame> frames = encoder.encode(message.sample);
  NCS_FUZZ_CHECK(encoder.saturated() == 0);  // decoded values fit their signals again
  NCS_FUZZ_CHECK(static_cast<int>(frames.size()) == layout.frames());
  Decoder again(layout, period_ns, link.key);
  for (std::size_t f = 0; f < frames.size(); ++f) {
    const FrameVerdict v = again.accept(frames[f]);
    NCS_FUZZ_CHECK(v == (f + 1 == frames.size() ? FrameVerdict::kSample : FrameVerdict::kPartial));
  }
  const auto& round = again.sample();
  const auto& round_header = ncs::transport::header_of(round.sample);
  NCS_FUZZ_CHECK(round_header.k % 256 == header.k % 256);
  NCS_FUZZ_CHECK(round_header.flags == header.flags);
  const auto round_vectors = ncs::transport::vectors_of(round.sample);
  for (int i = 0; i < vectors.first->size(); ++i)
    NCS_FUZZ_CHECK(same_bits((*round_vectors.first)(i), (*vectors.first)(i)));
  if (vectors.second)
    for (int i = 0; i < vectors.second->size(); ++i)
      NCS_FUZZ_CHECK(same_bits((*round_vectors.second)(i), (*vectors.second)(i)));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const std::int64_t period_ns = ncs::fuzz::can_fuzz_period_ns();
  const auto& links = ncs::fuzz::can_fuzz_links();
  const auto& link = links[data[0] % links.size()];
  Decoder decoder(link.layout, period_ns, link.key);
  const std::uint32_t base = link.layout.config().base_id;

  bool completed = false;
  std::size_t at = 1;
  while (at + 2 <= size) {
    Frame frame;
    const std::uint8_t a = data[at], b = data[at + 1];
    at += 2;
    frame.id = base + a % 20u - 2u;  // base_id >= 2 for every fuzzed link
    frame.fd = (b & 0x80) != 0;
    frame.len = frame.fd ? kFdLengths[(b & 0x7F) % kFdLengths.size()]
                         : static_cast<std::uint8_t>((b & 0x7F) % 9);
    const std::size_t available = std::min<std::size_t>(frame.len, size - at);
    if (available > 0) std::memcpy(frame.data.data(), data + at, available);
    at += available;
    const FrameVerdict verdict = decoder.accept(frame);
    if (verdict == FrameVerdict::kSample) {
      check_sample(link, decoder, period_ns);
      completed = true;
    }
  }
  if (completed) ++ncs::fuzz::accepted_inputs;
  return 0;
}
