#include "report_command.hpp"

#include <fmt/format.h>
#include <fmt/ostream.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "ncs/launch/commands.hpp"
#include "ncs/launch/run.hpp"

namespace ncs {

namespace fs = std::filesystem;

void add_report_command(CLI::App& app, ReportCommand& cmd) {
  cmd.subcommand = app.add_subcommand(
      "report",
      "Figures (PNG, SVG) and a self-contained HTML page of a run directory or an ncs sweep "
      "campaign");
  cmd.subcommand->add_option("dir", cmd.dir, "Run directory or campaign directory")->required();
  cmd.subcommand->add_option("--out", cmd.out_file, "The HTML page (default: DIR/report.html)");
}

int run_report(const ReportCommand& cmd, std::ostream& err) {
  // Beside the executable as the build tree lays it out: bin/ncs, share/ncs/ncs_report.py.
  const fs::path self = fs::path(executable_directory());
  const fs::path script = self.parent_path() / "share" / "ncs" / "ncs_report.py";
  std::error_code ec;
  if (!fs::is_regular_file(script, ec)) {
    fmt::print(err, "ncs report: the report script is missing: {}\n", script.string());
    return kExitRuntimeError;
  }
  // Debian's interpreter first: python3-matplotlib installs there, whatever PATH says.
  const char* python = ::access("/usr/bin/python3", X_OK) == 0 ? "/usr/bin/python3" : "python3";
  const std::string binary = (self / "ncs").string();
  ::setenv("NCS_BINARY", binary.c_str(), 1);
  std::vector<std::string> args = {python, script.string(), cmd.dir};
  if (!cmd.out_file.empty()) {
    args.emplace_back("--out");
    args.push_back(cmd.out_file);
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  err.flush();
  ::execvp(python, argv.data());
  fmt::print(err, "ncs report: cannot run {}: {} (Debian: apt-get install python3-matplotlib)\n",
             python, std::strerror(errno));
  return kExitRuntimeError;
}

}  // namespace ncs
