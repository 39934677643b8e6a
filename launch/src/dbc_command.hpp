// `ncs dbc [SCENARIO] [--out FILE]`: the DBC of a scenario's CAN links (ids, scaling, format).
#pragma once

#include <CLI/CLI.hpp>
#include <ostream>
#include <string>

namespace ncs {

struct DbcCommand {
  std::string scenario;  ///< TOML file; empty: the built-in cart-pole
  std::string out_file;  ///< empty: stdout
  CLI::App* subcommand = nullptr;
  [[nodiscard]] bool parsed() const { return subcommand != nullptr && subcommand->parsed(); }
};

/// Adds the `dbc` subcommand to `app`; `cmd` is filled in when it is parsed.
void add_dbc_command(CLI::App& app, DbcCommand& cmd);

/// Writes the DBC; 0, or kExitBadInput for a refused scenario, kExitRuntimeError when the
/// file cannot be written.
int run_dbc(const DbcCommand& cmd, std::ostream& out, std::ostream& err);

}  // namespace ncs
