// CRC-8 SAE J1850 check values, AES-128-CMAC against RFC 4493, key files.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "ncs/can/codec.hpp"
#include "ncs/can/crc8.hpp"

using namespace ncs::can;

namespace {

std::vector<std::uint8_t> hex(const std::string& s) {
  std::vector<std::uint8_t> out;
  for (std::size_t i = 0; i + 1 < s.size(); i += 2)
    out.push_back(static_cast<std::uint8_t>(std::stoi(s.substr(i, 2), nullptr, 16)));
  return out;
}

std::string tmp_file(const std::string& content) {
  std::string path = "/tmp/ncs_key_" + std::to_string(::getpid()) + "_" +
                     std::to_string(std::hash<std::string>{}(content)) + ".txt";
  std::ofstream(path) << content;
  return path;
}

}  // namespace

TEST(Crc8, CatalogueCheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(crc8_sae_j1850({reinterpret_cast<const std::uint8_t*>(s.data()), s.size()}), 0x4B);
}

// The examples of AUTOSAR's CRC library specification (SWS_Crc, CRC-8 SAE J1850).
TEST(Crc8, AutosarExamples) {
  const std::pair<const char*, std::uint8_t> cases[] = {
      {"00000000", 0x59},           {"F20183", 0x37}, {"0FAA0055", 0x79}, {"00FF5511", 0xB8},
      {"332255AABBCCDDEEFF", 0xCB}, {"926B55", 0x8C}, {"FFFFFFFF", 0x74}};
  for (const auto& [text, crc] : cases) EXPECT_EQ(crc8_sae_j1850(hex(text)), crc) << text;
}

TEST(Crc8, UpdateContinuesACalculation) {
  const auto all = hex("332255AABBCCDDEEFF");
  const auto head = crc8_sae_j1850({all.data(), 4});
  EXPECT_EQ(crc8_sae_j1850_update(head, {all.data() + 4, all.size() - 4}), crc8_sae_j1850(all));
}

// RFC 4493 section 4, all four examples.
TEST(AesCmac, Rfc4493Vectors) {
  AesKey key{};
  const auto k = hex("2b7e151628aed2a6abf7158809cf4f3c");
  std::copy(k.begin(), k.end(), key.begin());
  AesCmac cmac(key);
  const std::string m =
      "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
      "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710";
  const std::pair<std::size_t, const char*> cases[] = {{0, "bb1d6929e95937287fa37d129b756746"},
                                                       {16, "070a16b46b4d4144f79bdd9dd04a287c"},
                                                       {40, "dfa66747de9ae63030ca32611497c827"},
                                                       {64, "51f0bebf7e3b9d92fc49741779363cfe"}};
  const auto message = hex(m);
  for (const auto& [len, expected] : cases) {
    const CmacTag tag = cmac.tag({message.data(), len});
    EXPECT_EQ(std::vector<std::uint8_t>(tag.begin(), tag.end()), hex(expected)) << "Mlen " << len;
  }
  // The context is reused: the first tag again is unchanged.
  const CmacTag again = cmac.tag({message.data(), 0});
  EXPECT_EQ(std::vector<std::uint8_t>(again.begin(), again.end()), hex(cases[0].second));
}

TEST(AesCmac, KeyFileWithCommentsAndSpaces) {
  const auto path = tmp_file("# link key\n2b7e1516 28aed2a6\nabf71588 09cf4f3c\n");
  const AesKey key = read_key_file(path);
  EXPECT_EQ(key[0], 0x2b);
  EXPECT_EQ(key[15], 0x3c);
  std::remove(path.c_str());
}

TEST(AesCmac, BadKeyFilesNameTheFile) {
  const auto short_key = tmp_file("2b7e1516");
  try {
    read_key_file(short_key);
    FAIL() << "short key accepted";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(short_key), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("32 hex digits"), std::string::npos) << e.what();
  }
  std::remove(short_key.c_str());
  const auto not_hex = tmp_file("2b7e151628aed2a6abf7158809cf4fzz");
  EXPECT_THROW(read_key_file(not_hex), std::runtime_error);
  std::remove(not_hex.c_str());
  EXPECT_THROW(read_key_file("/nonexistent/key"), std::runtime_error);
}
