// The control plane's trailer: what verifies, what is refused and for which reason, the
// key derivation and the tag checked against the openssl command line as an independent
// oracle, and the ways a process is given its keys.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <string>
#include <vector>

#include "ncs/transport/child_process.hpp"
#include "ncs/transport/control_auth.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/protocol.hpp"

using namespace ncs::transport;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<std::uint8_t>;

AesKey key_of_bytes(std::uint8_t first) {
  AesKey k{};
  for (std::size_t i = 0; i < k.size(); ++i) k[i] = static_cast<std::uint8_t>(first + i);
  return k;
}

Bytes heartbeat_body() {
  ncs::heartbeat_t hb{};
  hb.process = "plant";
  hb.state = ncs::heartbeat_t::RUNNING;
  hb.counter_name = {"samples"};
  hb.counter = {42};
  hb.ncounters = 1;
  Bytes b(static_cast<std::size_t>(hb.getEncodedSize()));
  hb.encode(b.data(), 0, static_cast<int>(b.size()));
  return b;
}

std::string hex(const std::uint8_t* p, std::size_t n) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < n; ++i) {
    s += digits[p[i] >> 4];
    s += digits[p[i] & 15];
  }
  return s;
}

// AES-128-CMAC of `message` by the openssl command: an implementation other than ours.
std::string openssl_cmac(const AesKey& key, const Bytes& message) {
  const fs::path in = fs::temp_directory_path() / ("ncs-cmac-" + std::to_string(::getpid()));
  std::ofstream(in, std::ios::binary)
      .write(reinterpret_cast<const char*>(message.data()),
             static_cast<std::streamsize>(message.size()));
  ChildOptions o;
  o.argv = {"openssl",     "mac",       "-cipher",
            "AES-128-CBC", "-macopt",   "hexkey:" + hex(key.data(), key.size()),
            "-in",         in.string(), "CMAC"};
  o.search_path = true;
  const auto r = run_child(o);
  fs::remove(in);
  EXPECT_TRUE(r.status.success()) << r.err;
  std::string out;
  for (const char c : r.out)
    if (std::isxdigit(static_cast<unsigned char>(c))) out += static_cast<char>(std::tolower(c));
  return out;
}

struct Opened {
  AuthVerdict verdict;
  std::string sender;
  std::size_t body = 0;
};

Opened open_as(ControlAuthenticator& receiver, const std::string& channel, const Bytes& datagram,
               const std::vector<std::string>& senders = {"plant"}) {
  Opened o;
  o.verdict = receiver.open(channel, datagram.data(), datagram.size(), senders, o.sender, o.body);
  return o;
}

}  // namespace

TEST(ControlAuth, ASealedMessageOpensAsItsSenderWithItsBodyIntact) {
  const auto run = ControlKeys::from_run_key(key_of_bytes(1));
  ControlAuthenticator plant("plant", run), launcher(kLauncher, run);
  const Bytes body = heartbeat_body();
  Bytes sealed;
  plant.seal(kHeartbeatChannel, body, sealed);
  ASSERT_EQ(sealed.size(), body.size() + kTrailerBytes);
  EXPECT_TRUE(std::equal(body.begin(), body.end(), sealed.begin()));  // readable by LCM's own
  const Opened o = open_as(launcher, kHeartbeatChannel, sealed);
  EXPECT_EQ(o.verdict, AuthVerdict::kAccepted);
  EXPECT_EQ(o.sender, "plant");
  EXPECT_EQ(o.body, body.size());
}

TEST(ControlAuth, EveryAlteredByteIsRefused) {
  const auto run = ControlKeys::from_run_key(key_of_bytes(1));
  ControlAuthenticator plant("plant", run);
  Bytes sealed;
  plant.seal(kHeartbeatChannel, heartbeat_body(), sealed);
  for (std::size_t i = 0; i < sealed.size(); ++i) {
    Bytes bad = sealed;
    bad[i] ^= 0x01;
    ControlAuthenticator launcher(kLauncher, run);  // fresh: no sequence number heard yet
    const Opened o = open_as(launcher, kHeartbeatChannel, bad);
    EXPECT_NE(o.verdict, AuthVerdict::kAccepted) << "byte " << i;
  }
}

TEST(ControlAuth, EachRefusalHasItsReason) {
  const auto run = ControlKeys::from_run_key(key_of_bytes(1));
  ControlAuthenticator plant("plant", run), launcher(kLauncher, run);
  ControlAuthenticator outsider("plant", ControlKeys::from_run_key(key_of_bytes(99)));
  const Bytes body = heartbeat_body();
  Bytes genuine, other_key, later;
  plant.seal(kHeartbeatChannel, body, genuine);
  outsider.seal(kHeartbeatChannel, body, other_key);
  plant.seal(kHeartbeatChannel, body, later);

  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, body).verdict, AuthVerdict::kMalformed);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, Bytes(10, 0)).verdict, AuthVerdict::kMalformed);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, other_key).verdict, AuthVerdict::kBadMac);
  // Another channel is in the tag: the same bytes moved to NCS_TRUTH are forged.
  EXPECT_EQ(open_as(launcher, kTruthChannel, genuine).verdict, AuthVerdict::kBadMac);
  // Genuine, but not a sender this channel takes.
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, genuine, {"estimator"}).verdict,
            AuthVerdict::kUnknownSender);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, genuine).verdict, AuthVerdict::kAccepted);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, genuine).verdict, AuthVerdict::kReplayed);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, later).verdict, AuthVerdict::kAccepted);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, genuine).verdict, AuthVerdict::kReplayed);
  // A forged sequence number cannot move the window: the tag is checked first.
  Bytes far_ahead = later;
  far_ahead[far_ahead.size() - kTagBytes - 4 - 8] = 0x7f;  // the sequence number's top byte
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, far_ahead).verdict, AuthVerdict::kBadMac);
  Bytes next;
  plant.seal(kHeartbeatChannel, body, next);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, next).verdict, AuthVerdict::kAccepted);
}

TEST(ControlAuth, AProcessHoldsOnlyTheKeysItIsGiven) {
  const auto run = ControlKeys::from_run_key(key_of_bytes(1));
  const auto attacker_keys = run.subset({kAttacker, kLauncher});
  ControlAuthenticator attacker(kAttacker, attacker_keys), launcher(kLauncher, run);
  // It cannot sign as the plant: no key for it, so no authenticator at all.
  EXPECT_THROW(ControlAuthenticator("plant", attacker_keys), std::runtime_error);
  Bytes sealed;
  attacker.seal(kHeartbeatChannel, heartbeat_body(), sealed);
  EXPECT_EQ(open_as(launcher, kHeartbeatChannel, sealed, {kAttacker}).verdict,
            AuthVerdict::kAccepted);
  // The serialized subset parses back to the same keys, and nothing more.
  const auto parsed = ControlKeys::parse(attacker_keys.serialize(), "test");
  EXPECT_EQ(parsed.key_of(kAttacker), run.key_of(kAttacker));
  EXPECT_EQ(parsed.key_of(kLauncher), run.key_of(kLauncher));
  EXPECT_FALSE(parsed.key_of(kPlant).has_value());
  EXPECT_NE(run.key_of(kPlant), run.key_of(kAttacker));
}

TEST(ControlAuth, KeyDerivationAndTagMatchTheOpensslCommand) {
  const AesKey run_key = key_of_bytes(0x20);
  // SP 800-108 counter mode, built here byte by byte: 01 | label | 00 | context | 0080.
  Bytes kdf_input{1};
  for (const char c : std::string("ncs control plane"))
    kdf_input.push_back(static_cast<std::uint8_t>(c));
  kdf_input.push_back(0);
  for (const char c : std::string("estimator")) kdf_input.push_back(static_cast<std::uint8_t>(c));
  kdf_input.push_back(0x00);
  kdf_input.push_back(0x80);
  const AesKey k = derive_sender_key(run_key, "estimator");
  EXPECT_EQ(hex(k.data(), k.size()), openssl_cmac(run_key, kdf_input));

  ControlAuthenticator estimator("estimator", ControlKeys::from_run_key(run_key));
  Bytes sealed;
  estimator.seal(kResidualChannel, heartbeat_body(), sealed);
  Bytes signed_input(kResidualChannel, kResidualChannel + std::strlen(kResidualChannel));
  signed_input.push_back(0);
  signed_input.insert(signed_input.end(), sealed.begin(), sealed.end() - kTagBytes);
  EXPECT_EQ(hex(sealed.data() + sealed.size() - kTagBytes, kTagBytes),
            openssl_cmac(k, signed_input));
}

TEST(ControlAuth, BadKeyTextNamesItsSource) {
  for (const char* bad : {"", "ncs-control-keys 2\n", "ncs-control-keys 1\nplant 0011\n",
                          "ncs-control-keys 1\npl ant 00112233445566778899aabbccddeeff\n",
                          "ncs-control-keys 1\nplant 00112233445566778899aabbccddeefg\n"}) {
    try {
      ControlKeys::parse(bad, "the pipe");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("the pipe"), std::string::npos) << e.what();
    }
  }
}

TEST(ControlAuth, AKeyFileMustBePrivateRegularAndNoLink) {
  const fs::path dir = fs::temp_directory_path() / ("ncs-keyfile-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path key = dir / "run.key";
  std::ofstream(key) << "# a run key\n00112233445566778899aabbccddeeff\n";
  ASSERT_EQ(::chmod(key.c_str(), 0600), 0);
  EXPECT_EQ(read_private_key_file(key.string())[1], 0x11);
  const auto refused = [](const fs::path& p, const std::string& why) {
    try {
      read_private_key_file(p.string());
      ADD_FAILURE() << p << " accepted";
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(why), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
    }
  };
  ASSERT_EQ(::chmod(key.c_str(), 0640), 0);
  refused(key, "chmod 600");
  ASSERT_EQ(::chmod(key.c_str(), 0600), 0);
  fs::create_symlink(key, dir / "link.key");
  refused(dir / "link.key", "symbolic link");
  refused(dir, "not a regular file");
  refused(dir / "absent.key", "cannot be opened");
  fs::remove_all(dir);
}

TEST(ControlAuth, TheKeysComeFromAnInheritedPipeWhichIsThenGone) {
  int ends[2];
  ASSERT_EQ(::pipe(ends), 0);
  const auto run = ControlKeys::from_run_key(key_of_bytes(5));
  const std::string text = run.subset({kPlant, kLauncher}).serialize();
  ASSERT_EQ(::write(ends[1], text.data(), text.size()), static_cast<ssize_t>(text.size()));
  ::close(ends[1]);
  ASSERT_EQ(::setenv(kControlKeyFdEnv, std::to_string(ends[0]).c_str(), 1), 0);
  const ControlKeys got = control_keys_from_environment(kPlant);
  EXPECT_EQ(got.key_of(kPlant), run.key_of(kPlant));
  EXPECT_EQ(std::getenv(kControlKeyFdEnv), nullptr);
  EXPECT_EQ(::fcntl(ends[0], F_GETFD), -1);  // closed once read
  ::unsetenv(kControlKeyFileEnv);
  try {
    control_keys_from_environment(kPlant);
    ADD_FAILURE() << "no key source, yet keys";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(kControlKeyFileEnv), std::string::npos) << e.what();
  }
}

TEST(ControlAuth, TheBusRefusesToSignOrVerifyWithoutAKey) {
  // No LCM instance needed to see it: the check comes before any socket is used.
  EXPECT_THROW(
      {
        LcmBus bus("memq://");
        bus.publish_authenticated(kControlChannel, ncs::control_t{});
      },
      std::logic_error);
}
