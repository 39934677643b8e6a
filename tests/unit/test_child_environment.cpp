// What the launcher passes on of its own environment to a child it starts: not the
// variables that name what it hands each child out of band.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <string>

#include "ncs/transport/protocol.hpp"
#include "run_hosts.hpp"

namespace {

bool has(const std::vector<std::string>& env, const std::string& key) {
  return std::any_of(env.begin(), env.end(),
                     [&](const std::string& e) { return e.rfind(key + "=", 0) == 0; });
}

TEST(ChildEnvironment, TheLaunchersOwnKeysAndDesignAreNotPassedOn) {
  const char* out_of_band[] = {ncs::transport::kControlKeyFdEnv, ncs::transport::kControlKeyFileEnv,
                               ncs::transport::kDesignFdEnv};
  for (const char* key : out_of_band) ::setenv(key, "7", 1);
  ::setenv("NCS_TEST_PASSED_ON", "1", 1);
  const auto env = ncs::child_environment("plant", nullptr, "");
  for (const char* key : out_of_band) {
    EXPECT_FALSE(has(env, key)) << key;
    ::unsetenv(key);
  }
  EXPECT_TRUE(has(env, "NCS_TEST_PASSED_ON"));
  // A longer name that starts with one of them is another variable.
  ::setenv("NCS_DESIGN_FD_NOT", "1", 1);
  EXPECT_TRUE(has(ncs::child_environment("plant", nullptr, ""), "NCS_DESIGN_FD_NOT"));
  ::unsetenv("NCS_DESIGN_FD_NOT");
  ::unsetenv("NCS_TEST_PASSED_ON");
}

}  // namespace
