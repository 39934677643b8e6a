// libddsc and libcrypto are opened on first use, not at start-up: a binary linked as `ncs`
// is (ncs::launch, ncs::links) has neither mapped until it calls into it, and then has all
// it forwards. Each test case holds only in a process that has not loaded its library yet,
// as ctest runs them; the OpenSSL case comes first because libddsc loads libcrypto too.
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "ncs/dds/cyclone_library.hpp"
#include "ncs/transport/aes_cmac.hpp"

namespace {

bool mapped(const std::string& file_name_part) {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line))
    if (line.find(file_name_part) != std::string::npos) return true;
  return false;
}

TEST(LazyLibraries, OpensslLoadedOnFirstUseAndNotBefore) {
  EXPECT_FALSE(mapped("libcrypto")) << "libcrypto mapped before any OpenSSL call: linked?";
  // RFC 4493, example 2: AES-128-CMAC of one block.
  const ncs::transport::AesKey key{0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                   0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};
  const std::array<std::uint8_t, 16> message{0x6b, 0xc1, 0xbe, 0xe2, 0x2e, 0x40, 0x9f, 0x96,
                                             0xe9, 0x3d, 0x7e, 0x11, 0x73, 0x93, 0x17, 0x2a};
  const ncs::transport::CmacTag expected{0x07, 0x0a, 0x16, 0xb4, 0x6b, 0x4d, 0x41, 0x44,
                                         0xf7, 0x9b, 0xdd, 0x9d, 0xd0, 0x4a, 0x28, 0x7c};
  ncs::transport::AesCmac cmac(key);
  EXPECT_EQ(cmac.tag(message), expected);
  EXPECT_TRUE(mapped("libcrypto"));
}

TEST(LazyLibraries, CycloneDdsLoadedOnFirstUseAndNotBefore) {
  ASSERT_FALSE(ncs::dds::cyclone_dds_is_loaded());
  EXPECT_FALSE(mapped("libddsc")) << "libddsc mapped before any dds_* call: linked?";
  EXPECT_FALSE(mapped("libiceoryx"));

  // A real call through the forwards: a QoS object made and freed by libddsc.
  dds_qos_t* qos = dds_create_qos();
  ASSERT_NE(qos, nullptr);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 3);
  dds_delete_qos(qos);
  EXPECT_TRUE(ncs::dds::cyclone_dds_is_loaded());
  EXPECT_TRUE(mapped("libddsc"));
  EXPECT_STREQ(dds_strretcode(DDS_RETCODE_TIMEOUT), "Timeout");

  const std::filesystem::path file = ncs::dds::cyclone_dds_library_file();
  EXPECT_TRUE(std::filesystem::exists(file)) << file;
  EXPECT_NE(file.filename().string().find("libddsc"), std::string::npos) << file;
  ncs::dds::load_cyclone_dds();  // a second load is the first one
}

}  // namespace
