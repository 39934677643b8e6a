// `ncs report DIR [--out FILE]`: figures and an HTML page of a run or a campaign, drawn
// by launch/report/ncs_report.py with Debian's matplotlib.
#pragma once

#include <CLI/CLI.hpp>
#include <ostream>
#include <string>

namespace ncs {

struct ReportCommand {
  std::string dir;       ///< a run directory (summary.json) or a campaign (cells.json)
  std::string out_file;  ///< empty: DIR/report.html
  CLI::App* subcommand = nullptr;
  [[nodiscard]] bool parsed() const { return subcommand != nullptr && subcommand->parsed(); }
};

void add_report_command(CLI::App& app, ReportCommand& cmd);

/// Replaces this process with the report script under Debian's python3 (which has
/// python3-matplotlib), or returns kExitRuntimeError saying what is missing.
int run_report(const ReportCommand& cmd, std::ostream& err);

}  // namespace ncs
