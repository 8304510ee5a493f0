#pragma once
// A path that the test's CMake rule passes in an environment variable.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

namespace grainflow::testing {

/// The path in environment variable `name`; a test failure (and an empty path) when it is unset.
inline std::filesystem::path path_from_env(const char* name) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0') {
    ADD_FAILURE() << name << " is not set";
    return {};
  }
  return value;
}

}  // namespace grainflow::testing
