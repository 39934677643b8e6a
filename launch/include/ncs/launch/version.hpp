// The build's version and the git commit it was built from ("unknown" outside a checkout).
#pragma once

namespace ncs {

extern const char* const kVersion;
extern const char* const kGitCommit;

}  // namespace ncs
