// The fallback for real hosts, played out on host namespaces: each process is started by hand
// with exactly the command line `ncs run` prints for its host (manual_host_commands), and a
// launcher that starts nothing (RunOptions::spawn_processes = false) coordinates, records and
// scores them from the bridge. Real time: 15 s.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/core/system_design.hpp"
#include "ncs/dds/hosts.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/transport/netns.hpp"

using namespace ncs;

namespace {

std::string source(const std::string& f) { return std::string(NCS_SOURCE_DIR) + "/" + f; }

struct HandStarted {
  std::string host, command;
  pid_t pid = -1;
};

// The "on host NAME:" sections of manual_host_commands(), one command line each.
std::vector<HandStarted> commands_by_host(const std::string& text) {
  std::vector<HandStarted> out;
  std::istringstream in(text);
  std::string line, host;
  while (std::getline(in, line)) {
    if (line.rfind("  on host ", 0) == 0 && line.back() == ':') {
      host = line.substr(10, line.size() - 11);
    } else if (line.rfind("    ", 0) == 0 && !host.empty()) {
      out.push_back({host, line.substr(4)});
    } else {
      host.clear();
    }
  }
  return out;
}

int exit_code(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace

TEST(ManualHosts, ProcessesStartedByHandOnTheirHostsRunUnderALauncherThatStartsNothing) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root: host namespaces, veth pairs and a bridge";
  if (!transport::can_create_network_namespace())
    GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here (needs CAP_SYS_ADMIN)";
  transport::enter_private_network_namespace();

  const std::string path = source("scenarios/cart_pole_bias_hosts_dds.toml");
  const Scenario s = load_scenario_file(path);
  const SystemDesign d = design_system(s);
  const std::string url = run_lcm_url(s, "");
  EXPECT_EQ(url, dds::kMultiHostLcmUrl);

  std::vector<std::pair<std::string, std::string>> placements(s.hosts.begin(), s.hosts.end());
  dds::HostNetwork net(dds::HostNetwork::hosts_of(placements));

  // The run key the printed instructions ask for, one file shared by every "host".
  const std::string key_file = (std::filesystem::temp_directory_path() /
                                ("ncs-manual-" + std::to_string(::getpid()) + ".key"))
                                   .string();
  {
    std::random_device rd;  // a fresh run key, as the instructions say
    std::ofstream key(key_file);
    for (int i = 0; i < 4; ++i) key << std::hex << std::setw(8) << std::setfill('0') << rd();
    key << '\n';
  }
  ASSERT_EQ(::chmod(key_file.c_str(), 0600), 0);

  auto started = commands_by_host(manual_host_commands(s, path, url));
  ASSERT_EQ(started.size(), 4u) << manual_host_commands(s, path, url);
  const std::string bin = std::string(NCS_BINARY_DIR) + "/bin";
  for (auto& p : started) {
    // What the user types on that host, with its interface and key file filled in.
    std::string line = p.command;
    for (const auto& [placeholder, value] :
         {std::pair<std::string, std::string>{"<its interface>", "eth0"},
          {"<key file>", key_file}}) {
      const auto at = line.find(placeholder);
      ASSERT_NE(at, std::string::npos) << placeholder << " in " << line;
      line.replace(at, placeholder.size(), value);
    }
    const std::string shell = "PATH='" + bin + "':\"$PATH\"; " + line;
    const dds::HostNetwork::Host& host = net.host(p.host);
    p.pid = ::fork();
    ASSERT_GE(p.pid, 0);
    if (p.pid == 0) {
      if (net.enter(host) != 0) ::_exit(126);
      ::execl("/bin/sh", "sh", "-c", shell.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }

  // The launcher listens on the bridge, which reaches every host.
  ASSERT_EQ(::setenv("NCS_DDS_INTERFACE", dds::HostNetwork::kBridge, 1), 0);
  RunOptions opt;
  opt.scenario_path = path;
  opt.spawn_processes = false;
  opt.control_key_file = key_file;
  opt.progress = false;
  std::ostringstream err;
  const RunResult r = run_processes(s, d, opt, err);
  for (auto& p : started) EXPECT_EQ(exit_code(p.pid), 0) << p.host << ": " << p.command;
  std::filesystem::remove(key_file);

  EXPECT_TRUE(r.errors.empty()) << err.str();
  ASSERT_TRUE(r.started) << err.str();
  EXPECT_TRUE(r.score.stable) << r.score.unstable_reason;
  EXPECT_TRUE(r.score.passed()) << testing::PrintToString(r.score.failures);
  for (const auto& det : r.score.detectors) {
    if (det.name == "chi2" || det.name == "cusum") {
      EXPECT_TRUE(det.detection_delay_s.has_value()) << det.name;
    }
  }
  for (const char* p : {"plant", "estimator", "controller", "attacker"}) {
    EXPECT_TRUE(r.processes[p]["started"].get<bool>()) << p;
    EXPECT_TRUE(r.processes[p]["done"].get<bool>()) << p;
  }
  const auto& plant = r.processes["plant"]["counters"];
  const auto& estimator = r.processes["estimator"]["counters"];
  EXPECT_EQ(plant.value("link.sensor.delivered", -1), 1501);
  EXPECT_EQ(estimator.value("accepted", -1) + estimator.value("missing", -1), 1501);
  EXPECT_GT(r.links["actuation"]["received_by_launcher"].get<std::int64_t>(), 750);
}
