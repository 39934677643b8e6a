// The live progress line of `ncs run` on a terminal (rewritten in place) or a log (one
// line each time), kept apart from the messages printed around it.
#pragma once

#include <ostream>
#include <string>

namespace ncs {

class ProgressLine {
 public:
  ProgressLine(std::ostream& out, bool in_place) : out_(out), in_place_(in_place) {}
  /// Shows `line`; `final_line`: leave it standing.
  void show(const std::string& line, bool final_line);
  /// Removes a line shown in place, before other output.
  void clear();

 private:
  std::ostream& out_;
  bool in_place_;
  bool shown_ = false;
};

}  // namespace ncs
