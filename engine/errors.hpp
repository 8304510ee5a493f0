#pragma once
// The two kinds of failure a run can end in, mapped to the program's exit codes.
#include <stdexcept>
#include <string>

namespace grainflow {

/// Bad input (case file, command line, checkpoint): exit code 2. The message names the file,
/// the key and what was expected.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Failure while running (instability, a particle escaping the domain): exit code 1.
class RunError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown on the ranks that did not fail when another rank's RunError stops a parallel run at
/// the same step; the failing rank reports why.
class PeerFailure : public RunError {
 public:
  using RunError::RunError;
};

inline constexpr int kExitSuccess = 0;
inline constexpr int kExitRunFailure = 1;
inline constexpr int kExitBadInput = 2;

}  // namespace grainflow
