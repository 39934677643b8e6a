// `ncs dbc`: load the scenario, describe its CAN id blocks with ncs::can::write_dbc.
#include "dbc_command.hpp"

#include <fmt/format.h>

#include <fstream>

#include "ncs/can/dbc.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/launch/commands.hpp"

namespace ncs {

void add_dbc_command(CLI::App& app, DbcCommand& cmd) {
  cmd.subcommand = app.add_subcommand(
      "dbc",
      "Write the DBC of a scenario's CAN frames (ids, scaling, signals named from the model)");
  cmd.subcommand->add_option("scenario", cmd.scenario,
                             "Scenario TOML file (default: built-in cart-pole)");
  cmd.subcommand->add_option("--out", cmd.out_file, "Write here (default: stdout)");
}

int run_dbc(const DbcCommand& cmd, std::ostream& out, std::ostream& err) {
  std::string text;
  try {
    const Scenario s = cmd.scenario.empty() ? default_scenario() : load_scenario_file(cmd.scenario);
    text = can::scenario_dbc(s);
  } catch (const std::exception& e) {
    err << "ncs dbc: " << e.what() << '\n';
    return kExitBadInput;
  }
  if (cmd.out_file.empty()) {
    out << text;
    return out ? kExitOk : kExitRuntimeError;
  }
  std::ofstream file(cmd.out_file, std::ios::binary | std::ios::trunc);
  file << text;
  file.close();
  if (!file) {
    err << fmt::format("ncs dbc: cannot write {}\n", cmd.out_file);
    return kExitRuntimeError;
  }
  return kExitOk;
}

}  // namespace ncs
