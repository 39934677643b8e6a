// forge_heartbeat URL PROCESS STATE COUNT: publishes COUNT heartbeats claiming to be
// PROCESS in STATE, 20 ms apart, as an attacker inside a run's network namespace would.
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <ncs/heartbeat_t.hpp>
#include <thread>

int main(int argc, char** argv) {
  if (argc != 5) {
    std::cerr << "usage: forge_heartbeat URL PROCESS STATE COUNT\n";
    return 2;
  }
  lcm::LCM bus(argv[1]);
  if (!bus.good()) {
    std::cerr << "forge_heartbeat: LCM unavailable at " << argv[1] << '\n';
    return 1;
  }
  ncs::heartbeat_t hb{};
  hb.process = argv[2];
  hb.state = static_cast<std::int8_t>(std::atoi(argv[3]));
  hb.ncounters = 0;
  for (int i = 0, n = std::atoi(argv[4]); i < n; ++i) {
    if (bus.publish("NCS_HEARTBEAT", &hb) != 0) return 1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a sender's own pace
  }
  return 0;
}
