// The run directory never lies: a run appears only complete, one writer at a time, no
// symbolic link followed, an earlier run kept, every write checked.
#include <fcntl.h>
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <sstream>
#include <string>

#include "event_log.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/launch/run_directory.hpp"
#include "ncs/transport/protocol.hpp"

namespace fs = std::filesystem;
using ncs::RunDirectory;
using ncs::RunDirectoryError;

namespace {

class RunDirectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            fmt::format("ncs-rundir-{}-{}", ::getpid(),
                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // A complete run at `dir`: a summary saying `what`.
  void complete_run(const fs::path& dir, const std::string& what, bool force = false) {
    RunDirectory run(dir.string(), force);
    auto f = run.create("summary.json");
    f->write(what);
    f->close();
    run.commit();
  }
  static std::string text(const fs::path& file) {
    std::ifstream in(file);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  // The refusal's message; empty when it was not refused.
  static std::string refusal(const fs::path& dir, bool force) {
    try {
      RunDirectory run(dir.string(), force);
    } catch (const RunDirectoryError& e) {
      EXPECT_TRUE(e.refusal()) << e.what();
      return e.what();
    }
    return "";
  }

  fs::path root_;
};

}  // namespace

TEST_F(RunDirectoryTest, ARunAppearsOnlyWhenCommitted) {
  const fs::path dir = root_ / "run";
  {
    RunDirectory run(dir.string(), false);
    auto f = run.create("summary.json");
    f->write("{}\n");
    f->close();
    EXPECT_FALSE(fs::exists(dir));
    EXPECT_TRUE(fs::exists(root_ / "run.incomplete" / "summary.json"));
    EXPECT_TRUE(fs::exists(root_ / ".run.lock"));
    run.commit();
  }
  EXPECT_EQ(text(dir / "summary.json"), "{}\n");
  EXPECT_FALSE(fs::exists(root_ / "run.incomplete"));
  EXPECT_FALSE(fs::exists(root_ / ".run.lock"));  // released and removed
}

TEST_F(RunDirectoryTest, AnInterruptedRunStaysVisiblyIncompleteAndIsKept) {
  const fs::path dir = root_ / "run";
  {
    RunDirectory run(dir.string(), false);
    auto f = run.create("events.lcmlog");
    f->write("partial");
    f->close();
  }  // never committed: interrupted
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_EQ(text(root_ / "run.incomplete" / "events.lcmlog"), "partial");
  EXPECT_NE(refusal(dir, false).find("run.incomplete holds an interrupted run"), std::string::npos);
  EXPECT_EQ(text(root_ / "run.incomplete" / "events.lcmlog"), "partial");
  complete_run(dir, "new", true);
  EXPECT_EQ(text(dir / "summary.json"), "new");
  EXPECT_FALSE(fs::exists(root_ / "run.incomplete"));
}

TEST_F(RunDirectoryTest, AnEarlierRunIsReplacedOnlyWithForce) {
  const fs::path dir = root_ / "run";
  complete_run(dir, "first");
  EXPECT_NE(refusal(dir, false).find("holds an earlier run; give --force"), std::string::npos);
  EXPECT_EQ(text(dir / "summary.json"), "first");
  complete_run(dir, "second", true);
  EXPECT_EQ(text(dir / "summary.json"), "second");
  // An empty directory holds no run: nothing to lose, no --force needed.
  fs::create_directories(root_ / "empty");
  complete_run(root_ / "empty", "third");
  EXPECT_EQ(text(root_ / "empty" / "summary.json"), "third");
}

TEST_F(RunDirectoryTest, ForceNeverReplacesADirectoryHoldingOtherFiles) {
  const fs::path dir = root_ / "home";
  fs::create_directories(dir);
  std::ofstream(dir / "thesis.tex") << "years of work";
  EXPECT_NE(refusal(dir, true).find("holds 'thesis.tex', which no run writes"), std::string::npos);
  EXPECT_EQ(text(dir / "thesis.tex"), "years of work");
}

TEST_F(RunDirectoryTest, ASecondWriterIsRefused) {
  const fs::path dir = root_ / "run";
  RunDirectory first(dir.string(), false);
  const std::string why = refusal(dir, true);
  EXPECT_NE(why.find("another run is writing"), std::string::npos) << why;
  auto f = first.create("summary.json");
  f->write("mine");
  f->close();
  first.commit();
  EXPECT_EQ(text(dir / "summary.json"), "mine");
}

TEST_F(RunDirectoryTest, NoSymbolicLinkIsFollowed) {
  const fs::path target = root_ / "unrelated";
  fs::create_directories(target);
  std::ofstream(target / "summary.json") << "not a run's";
  fs::create_directory_symlink(target, root_ / "run");
  for (bool force : {false, true})
    EXPECT_NE(refusal(root_ / "run", force).find("is a symbolic link"), std::string::npos);
  EXPECT_EQ(text(target / "summary.json"), "not a run's");
  // Nor a planted lock file.
  fs::create_symlink(target / "summary.json", root_ / ".other.lock");
  EXPECT_NE(refusal(root_ / "other", false).find("is a symbolic link"), std::string::npos);
  EXPECT_EQ(text(target / "summary.json"), "not a run's");
}

TEST_F(RunDirectoryTest, APathNamingNoDirectoryIsRefused) {
  for (const std::string bad : {"", "/", ".", "..", "runs/.."}) {
    SCOPED_TRACE(bad);
    EXPECT_NE(refusal(bad, true).find("names no run directory"), std::string::npos);
  }
}

TEST(RunFile, AFullDiskIsAClearError) {
  const int fd = ::open("/dev/full", O_WRONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  ncs::RunFile file(fd, "/dev/full");
  file.write("x");  // buffered
  try {
    file.flush();
    FAIL() << "a write to /dev/full succeeded";
  } catch (const RunDirectoryError& e) {
    EXPECT_FALSE(e.refusal());
    EXPECT_EQ(std::string(e.what()), "writing /dev/full failed: No space left on device");
  }
}

TEST(RunFile, AFullDiskThroughTheStreamIsReportedOnClose) {
  const int fd = ::open("/dev/full", O_WRONLY | O_CLOEXEC);
  ASSERT_GE(fd, 0);
  ncs::RunFile file(fd, "/dev/full");
  for (int i = 0; i < 10000; ++i) file.stream() << "a row of timeseries.csv\n";
  EXPECT_TRUE(file.stream().bad());
  EXPECT_EQ(file.error(), ENOSPC);
  EXPECT_THROW(file.close(), RunDirectoryError);
}

TEST_F(RunDirectoryTest, TheEventLogReadsBackWithLcmsOwnReader) {
  const std::string path = (root_ / "events.lcmlog").string();
  {
    ncs::EventLogWriter log(path);
    for (int i = 0; i < 300; ++i) {
      const std::string data = fmt::format("payload {}", i);
      log.write(1'000'000 + i, i % 2 ? "NCS_SENSOR" : "NCS_HEARTBEAT", data.data(), data.size());
      if (i == 100) log.flush();
    }
    log.close();
  }
  lcm::LogFile in(path, "r");
  ASSERT_TRUE(in.good());
  int n = 0;
  while (const lcm::LogEvent* ev = in.readNextEvent()) {
    EXPECT_EQ(ev->eventnum, n);
    EXPECT_EQ(ev->timestamp, 1'000'000 + n);
    EXPECT_EQ(ev->channel, n % 2 ? "NCS_SENSOR" : "NCS_HEARTBEAT");
    EXPECT_EQ(
        std::string(static_cast<const char*>(ev->data), static_cast<std::size_t>(ev->datalen)),
        fmt::format("payload {}", n));
    ++n;
  }
  EXPECT_EQ(n, 300);
  // An existing file is never overwritten.
  EXPECT_THROW(ncs::EventLogWriter{path}, RunDirectoryError);
}

// The scenario reader keeps its own list of the run protocol's channels (core cannot see
// transport/): each of them is refused as a link's channel.
TEST(ScenarioChannels, TheRunProtocolsChannelsAreNoLinksChannel) {
  for (const char* channel : {ncs::transport::kTruthChannel, ncs::transport::kResidualChannel,
                              ncs::transport::kHeartbeatChannel, ncs::transport::kControlChannel,
                              ncs::transport::kAttackChannel}) {
    SCOPED_TRACE(channel);
    const std::string text = fmt::format(
        "[plant]\nmodel = \"double_integrator\"\nTs = 0.1\n[links.sensor]\nchannel = \"{}\"\n",
        channel);
    try {
      ncs::load_scenario_string(text, "s.toml");
      ADD_FAILURE() << "accepted";
    } catch (const ncs::ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find("s.toml:5: links.sensor.channel"), std::string::npos)
          << e.what();
    }
  }
}
