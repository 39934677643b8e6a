// The design `ncs run` hands its processes: every field back bit for bit, tied to the
// scenario text and seed, and every truncated, corrupted or foreign byte string refused
// without a crash or an allocation the bytes do not pay for.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "ncs/core/design_codec.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/transport/node_main.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/sealed_memory_file.hpp"

namespace fs = std::filesystem;
using ncs::decode_design;
using ncs::DesignDecodeError;
using ncs::encode_design;

namespace {

struct Solved {
  std::string text;
  ncs::Scenario scenario;
  ncs::SystemDesign design;
  std::string bytes;
};

Solved solve(const std::string& name) {
  Solved s;
  const std::string path = std::string(NCS_SOURCE_DIR) + "/scenarios/" + name + ".toml";
  s.text = ncs::read_scenario_text(path);
  s.scenario = ncs::load_scenario_string(s.text, path);
  s.design = ncs::design_system(s.scenario);
  s.bytes = encode_design(s.design, s.text, s.scenario.seed);
  return s;
}

std::string error_of(const std::string& bytes, const Solved& s) {
  try {
    decode_design(bytes, s.text, s.scenario.seed, s.scenario, "test bytes");
  } catch (const DesignDecodeError& e) {
    return e.what();
  }
  return "";
}

// Offset of the first byte after the header (magic, version, seed, text size, text).
std::size_t header_size(const Solved& s) { return 8 + 4 + 8 + 8 + s.text.size(); }

TEST(DesignCodec, EveryShippedScenarioComesBackBitForBit) {
  int scenarios = 0;
  for (const auto& entry : fs::directory_iterator(std::string(NCS_SOURCE_DIR) + "/scenarios")) {
    if (entry.path().extension() != ".toml") continue;
    const Solved s = solve(entry.path().stem().string());
    const ncs::SystemDesign back =
        decode_design(s.bytes, s.text, s.scenario.seed, s.scenario, "test");
    // Every field is written, so equal bytes are equal designs.
    EXPECT_EQ(encode_design(back, s.text, s.scenario.seed), s.bytes) << entry.path();
    EXPECT_EQ(back.K, s.design.K) << entry.path();
    EXPECT_EQ(back.stationary_nominal.joint, s.design.stationary_nominal.joint) << entry.path();
    EXPECT_EQ(back.structure.modes.size(), s.design.structure.modes.size()) << entry.path();
    EXPECT_LE(s.bytes.size(), ncs::max_encoded_design_bytes(s.scenario, s.text.size()))
        << entry.path();
    ++scenarios;
  }
  EXPECT_GE(scenarios, 10);
}

TEST(DesignCodec, EveryTruncationIsRefused) {
  const Solved s = solve("cart_pole_sensor_loss");
  for (std::size_t n = 0; n < s.bytes.size(); ++n) {
    const std::string message = error_of(s.bytes.substr(0, n), s);
    ASSERT_NE(message, "") << "a prefix of " << n << " of " << s.bytes.size() << " bytes";
    ASSERT_NE(message.find("test bytes"), std::string::npos) << message;
  }
  EXPECT_NE(error_of(s.bytes + '\0', s).find("1 bytes after the design"), std::string::npos);
}

TEST(DesignCodec, AnotherScenarioTextOrSeedIsRefused) {
  const Solved s = solve("cart_pole");
  EXPECT_NE(error_of(encode_design(s.design, s.text + " ", s.scenario.seed), s)
                .find("another scenario text"),
            std::string::npos);
  const std::string other_seed = encode_design(s.design, s.text, s.scenario.seed + 1);
  EXPECT_NE(error_of(other_seed, s).find("solved for seed"), std::string::npos)
      << error_of(other_seed, s);
  std::string version = s.bytes;
  version[8] = 2;
  EXPECT_NE(error_of(version, s).find("format version 2"), std::string::npos);
  std::string magic = s.bytes;
  magic[0] = 'X';
  EXPECT_NE(error_of(magic, s).find("not an encoded design"), std::string::npos);
  // The same text and seed, a scenario of other sizes: the sizes are checked too.
  const Solved motor = solve("dc_motor");
  try {
    decode_design(s.bytes, s.text, s.scenario.seed, motor.scenario, "test bytes");
    ADD_FAILURE() << "a cart-pole design taken for a DC motor";
  } catch (const DesignDecodeError& e) {
    EXPECT_NE(std::string(e.what()).find("the scenario's model needs"), std::string::npos)
        << e.what();
  }
}

TEST(DesignCodec, AbsurdSizesAreRefusedBeforeAllocating) {
  const Solved s = solve("cart_pole");
  const std::size_t at = header_size(s);  // op.x's element count
  std::string huge = s.bytes;
  const std::int64_t side = std::int64_t{1} << 40;
  std::memcpy(huge.data() + at, &side, sizeof side);
  EXPECT_NE(error_of(huge, s).find("a size of 1099511627776"), std::string::npos)
      << error_of(huge, s);
  const std::int64_t big = std::int64_t{1} << 20;  // within a side, more than the bytes hold
  std::memcpy(huge.data() + at, &big, sizeof big);
  EXPECT_NE(error_of(huge, s).find("1048576 elements of 8 bytes"), std::string::npos)
      << error_of(huge, s);
  const std::int64_t negative = -1;
  std::memcpy(huge.data() + at, &negative, sizeof negative);
  EXPECT_NE(error_of(huge, s).find("a size of -1"), std::string::npos);
}

// What the processes compute with, forged in a design whose bytes are otherwise well
// formed: each is refused, naming the field. Before, an empty delayed.Phi let Gamma0 of any
// size through to the estimator's C·Γ₀ (a read past the matrix), and Nx, Nu of any shape
// through to the controller's Nx·r.
TEST(DesignCodec, ForgedFieldsTheProcessesComputeWithAreRefused) {
  const Solved cart = solve("cart_pole");
  const Solved motor = solve("dc_motor");  // the shipped scenario with a set-point
  ASSERT_GT(motor.scenario.controller.reference.size(), 0);
  ASSERT_EQ(cart.scenario.controller.reference.size(), 0);
  const auto n = cart.scenario.model->n(), m = cart.scenario.model->m();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Forgery {
    const char* what;
    const Solved* of;
    std::function<void(ncs::SystemDesign&)> forge;
    const char* message;
  };
  const std::vector<Forgery> forgeries = {
      {"no delayed model, Gamma0 a row short", &cart,
       [&](auto& d) {
         d.delayed.Phi = ncs::Matrix();
         d.delayed.Gamma0 = ncs::Matrix::Zero(n - 1, m);
       },
       "delayed.Phi is 0x0"},
      {"Gamma0 a row short", &cart,
       [&](auto& d) { d.delayed.Gamma0 = ncs::Matrix::Zero(n - 1, m); }, "delayed.Gamma0 is"},
      {"Gamma1 a column long", &cart,
       [&](auto& d) { d.delayed.Gamma1 = ncs::Matrix::Zero(n, m + 1); }, "delayed.Gamma1 is"},
      {"a set-point gain without a set-point", &cart,
       [&](auto& d) { d.Nx = ncs::Matrix::Zero(n, 1); }, "Nx is 4x1"},
      {"no set-point gain for a set-point", &motor, [](auto& d) { d.Nx = ncs::Matrix(); },
       "Nx is 0x0"},
      {"a set-point gain a column long", &motor,
       [](auto& d) { d.Nu.conservativeResize(d.Nu.rows(), d.Nu.cols() + 1); }, "Nu is"},
      {"a NaN in K", &cart, [&](auto& d) { d.K(0, 1) = nan; }, "K holds a NaN or an infinity"},
      {"an infinity in P0", &cart, [&](auto& d) { d.P0(2, 2) = inf; }, "P0 holds"},
      {"a NaN in the operating point", &cart, [&](auto& d) { d.op.u(0) = nan; }, "op.u holds"},
      {"a NaN zero", &motor,
       [&](auto& d) {
         d.invariant_zeros_discrete.push_back({nan, 0.0});
       },
       "invariant_zeros_discrete holds"},
      {"a negative number of delay periods", &cart, [](auto& d) { d.delayed.whole_periods = -1; },
       "-1 whole periods"},
      {"more delay periods than the estimator keeps", &cart,
       [](auto& d) { d.delayed.whole_periods = ncs::kMaxKnownDelayPeriods + 1; },
       "129 whole periods"},
      {"a fraction of a period as long as the period", &cart,
       [](auto& d) { d.delayed.fraction_s = d.delayed.Ts; }, "s, not a delay the estimator follows"},
      {"another known delay", &cart, [](auto& d) { d.delayed.delay_s += 0.01; },
       "the scenario's are"},
      {"another sample period", &cart, [](auto& d) { d.delayed.Ts *= 2.0; }, "the scenario's are"},
  };
  for (const Forgery& f : forgeries) {
    ncs::SystemDesign d = f.of->design;
    f.forge(d);
    const std::string message = error_of(encode_design(d, f.of->text, f.of->scenario.seed), *f.of);
    EXPECT_NE(message.find(f.message), std::string::npos) << f.what << ": " << message;
    EXPECT_NE(message.find("test bytes"), std::string::npos) << f.what << ": " << message;
  }
}

// Corrupted bytes are refused or read as some design; nothing else happens.
TEST(DesignCodec, CorruptedBytesAreRefusedOrReadNeverCrash) {
  const Solved s = solve("cart_pole_sensor_loss");
  std::mt19937_64 rng(14);
  int refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = s.bytes;
    const int flips = 1 + static_cast<int>(rng() % 4);
    for (int f = 0; f < flips; ++f)
      bytes[header_size(s) + rng() % (bytes.size() - header_size(s))] ^=
          static_cast<char>(1u << (rng() % 8));
    try {
      decode_design(bytes, s.text, s.scenario.seed, s.scenario, "test bytes");
    } catch (const DesignDecodeError&) {
      ++refused;
    }
  }
  // Most flips land in a double and read as another number; the sizes and flags catch
  // the rest.
  EXPECT_GT(refused, 0);
  EXPECT_LT(refused, 3000);
}

TEST(SealedMemoryFile, HandsItsBytesAndNothingChangesThem) {
  const std::string bytes(100000, 'x');
  const auto fd = ncs::transport::sealed_memory_file("test", bytes);
  EXPECT_EQ(ncs::transport::read_sealed_memory_file(fd.get(), bytes.size(), "test"), bytes);
  EXPECT_LT(::write(fd.get(), "y", 1), 0);
  EXPECT_EQ(errno, EPERM);
  EXPECT_LT(::ftruncate(fd.get(), 10), 0);
  EXPECT_THROW(ncs::transport::read_sealed_memory_file(fd.get(), bytes.size() - 1, "test"),
               std::runtime_error);
}

TEST(SealedMemoryFile, AnythingElseIsRefused) {
  const ncs::transport::FileDescriptor open_memfd(::memfd_create("open", MFD_ALLOW_SEALING));
  ASSERT_TRUE(open_memfd.valid());
  try {
    ncs::transport::read_sealed_memory_file(open_memfd.get(), 1 << 20, "test");
    ADD_FAILURE() << "an unsealed memfd was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not sealed"), std::string::npos) << e.what();
  }
  int ends[2];
  ASSERT_EQ(::pipe(ends), 0);
  const ncs::transport::FileDescriptor r(ends[0]), w(ends[1]);
  try {
    ncs::transport::read_sealed_memory_file(r.get(), 1 << 20, "test");
    ADD_FAILURE() << "a pipe was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("not a sealed memory file"), std::string::npos)
        << e.what();
  }
}

class DesignForProcess : public ::testing::Test {
 protected:
  void TearDown() override { ::unsetenv(ncs::transport::kDesignFdEnv); }
  static int hand(const std::string& bytes) {
    // The descriptor the child inherits; design_for_process closes it once read.
    const int fd = ncs::transport::sealed_memory_file("test design", bytes).release();
    ::setenv(ncs::transport::kDesignFdEnv, std::to_string(fd).c_str(), 1);
    return fd;
  }
};

TEST_F(DesignForProcess, SolvesItsOwnWithoutOne) {
  const Solved s = solve("cart_pole");
  EXPECT_EQ(ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed).K, s.design.K);
}

TEST_F(DesignForProcess, RunsWithTheHandedDesignNotItsOwn) {
  Solved s = solve("cart_pole");
  s.design.K *= 2.0;  // not what it would solve: proof that it took this one
  const int fd = hand(encode_design(s.design, s.text, s.scenario.seed));
  EXPECT_EQ(ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed).K, s.design.K);
  EXPECT_EQ(::fcntl(fd, F_GETFD), -1);                            // closed after reading
  EXPECT_EQ(std::getenv(ncs::transport::kDesignFdEnv), nullptr);  // and not read again
}

TEST_F(DesignForProcess, RefusesOneForAnotherSeedOrNoDescriptor) {
  const Solved s = solve("cart_pole");
  hand(encode_design(s.design, s.text, s.scenario.seed + 1));
  EXPECT_THROW(ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed),
               DesignDecodeError);
  // The scenario's seed in the bytes, a process started with --seed: the seed it runs counts.
  hand(s.bytes);
  EXPECT_THROW(ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed + 7),
               DesignDecodeError);
  ::setenv(ncs::transport::kDesignFdEnv, "3x", 1);
  EXPECT_THROW(ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed),
               std::runtime_error);
}

// A memory file larger than any design of the model is refused before it is read.
TEST_F(DesignForProcess, RefusesMoreBytesThanTheModelsDesignCanHave) {
  const Solved s = solve("cart_pole");
  const std::size_t bound = ncs::max_encoded_design_bytes(s.scenario, s.text.size());
  hand(s.bytes + std::string(bound - s.bytes.size() + 1, '\0'));
  try {
    ncs::transport::design_for_process(s.scenario, s.text, s.scenario.seed);
    ADD_FAILURE() << "a memory file of " << bound + 1 << " bytes was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("more than the " + std::to_string(bound) + " allowed"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
