// The serialized payload of a DDS sample as it arrives in an RTPS DATA submessage (a
// 4-byte encapsulation header, then XCDR1 or XCDR2 data), and the steps Cyclone DDS takes
// with it before a reader's dds_take() hands the struct over: dds_stream_normalize (the
// bounds and byte-order pass that refuses malformed data) and dds_stream_read_sample (into
// the IDL struct), as its default serdata calls them. Shared by the dds_sample fuzz target
// and the corpus generator.
#pragma once

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include <bit>
#include <cstdint>
#include <cstring>
#include <memory>
#include <vector>

#include "ncs.h"  // idlc's output for msgs/ncs.idl
#include "ncs/transport/link_sample.hpp"

namespace ncs::fuzz {

inline const dds_topic_descriptor_t& dds_descriptor(transport::SampleKind kind) {
  switch (kind) {
    case transport::SampleKind::kSensor:
      return ncs_dds_SensorSample_desc;
    case transport::SampleKind::kEstimate:
      return ncs_dds_EstimateSample_desc;
    case transport::SampleKind::kActuation:
      break;
  }
  return ncs_dds_ActuationSample_desc;
}

/// A sample struct of one IDL type, freed with everything it holds.
struct DdsSample {
  const dds_topic_descriptor_t* desc;
  void* data;
  explicit DdsSample(const dds_topic_descriptor_t& d) : desc(&d), data(dds_alloc(d.m_size)) {}
  ~DdsSample() { dds_sample_free(data, desc, DDS_FREE_ALL); }
  DdsSample(const DdsSample&) = delete;
  DdsSample& operator=(const DdsSample&) = delete;
};

/// The parts of Cyclone's default sertype its CDR normalizer and reader use, for a topic
/// descriptor (no domain needed): the type's ops and layout; no key, no memcpy shortcut.
inline ddsi_sertype_default sertype(const dds_topic_descriptor_t& desc) {
  ddsi_sertype_default type{};
  type.type.size = desc.m_size;
  type.type.align = desc.m_align;
  type.type.flagset = desc.m_flagset;
  type.type.ops.nops = desc.m_nops;
  type.type.ops.ops = const_cast<std::uint32_t*>(desc.m_ops);
  return type;
}

/// Encapsulation identifiers of the plain (final-type) encodings, XCDR1 and XCDR2, as the
/// two header bytes read big-endian.
inline constexpr std::uint16_t kCdrBe = 0x0000, kCdrLe = 0x0001, kCdr2Be = 0x0006, kCdr2Le = 0x0007;

/// `payload` (header included) into `out` the way Cyclone's default serdata does: false
/// for an encoding other than XCDR1 (plain CDR) or data the normalizer refuses.
inline bool dds_deserialize(const std::uint8_t* payload, std::size_t size, DdsSample& out) {
  if (size < 4 || size > 0xFFFFFFF0u) return false;
  const auto id = static_cast<std::uint16_t>((payload[0] << 8) | payload[1]);
  const auto options = static_cast<std::uint16_t>((payload[2] << 8) | payload[3]);
  // XCDR1 only, the encoding the loop's writers use (endpoint_qos): in XCDR2, where 8-byte
  // members align to 4, Cyclone 0.10.2 (Debian 12) checks room for only 4 bytes of each
  // before it takes 8, so a forged payload makes dds_stream_read_sample read past the buffer
  // (docs/fuzzing.md, "Findings"; tests/fuzz/known_issues/dds_sample/).
  if (id != kCdrBe && id != kCdrLe) return false;
  const std::uint32_t xcdr = 1;
  const bool big_endian = (id & 1) == 0;
  const bool bswap = big_endian != (std::endian::native == std::endian::big);
  const std::uint32_t pad = options & 3u;
  const auto body = static_cast<std::uint32_t>(size - 4);
  if (body < pad) return false;
  // An exact-size heap copy: the normalizer works in place, and reads past it are real.
  std::unique_ptr<char[]> data(new char[body == 0 ? 1 : body]);
  if (body > 0) std::memcpy(data.get(), payload + 4, body);
  std::uint32_t actual = 0;
  const ddsi_sertype_default type = sertype(*out.desc);
  if (!dds_stream_normalize(data.get(), body - pad, bswap, xcdr, &type, false, &actual))
    return false;
  dds_istream_t is;
  dds_istream_init(&is, actual, data.get(), xcdr);
  dds_stream_read_sample(&is, out.data, &type);
  dds_istream_fini(&is);
  return true;
}

/// The serialized payload of `sample` (little-endian XCDR`xcdr`), header included, as
/// Cyclone's writer puts it on the wire.
inline std::vector<std::uint8_t> dds_serialize(const DdsSample& sample, std::uint32_t xcdr) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, xcdr);
  dds_stream_writeLE(&os, static_cast<const char*>(sample.data), sample.desc->m_ops);
  const std::uint16_t id = xcdr == 2 ? kCdr2Le : kCdrLe;
  const std::uint32_t pad = (4 - os.x.m_index % 4) % 4;
  // Sized once and filled (GCC 12 warns, wrongly, of an out-of-bounds copy for a vector
  // grown from a 4-byte initializer list by insert()).
  std::vector<std::uint8_t> out(4 + os.x.m_index + pad, 0);
  out[0] = static_cast<std::uint8_t>(id >> 8);
  out[1] = static_cast<std::uint8_t>(id & 0xFF);
  out[3] = static_cast<std::uint8_t>(pad);
  if (os.x.m_index > 0) std::memcpy(out.data() + 4, os.x.m_buffer, os.x.m_index);
  dds_ostreamLE_fini(&os);
  return out;
}

}  // namespace ncs::fuzz
