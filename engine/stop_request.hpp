#pragma once
// Requests to end a run early with a checkpoint: SIGTERM, SIGINT, SIGUSR1 (what a scheduler or
// Ctrl-C sends) and a wall-time limit. A request is only noted here; the time loop OR-reduces it
// with its per-step failure reduction, so that every rank stops after the same step.
#include <string>

namespace grainflow {

/// The request code of the wall-time limit (signals use their own numbers, all below it).
inline constexpr int kWallTimeLimit = 1000;

/// Installs the handlers for SIGTERM, SIGINT and SIGUSR1. The first signal sets this rank's
/// request; a second one ends the process at once with exit code 128 + signal.
void install_stop_handlers();
/// From now on, a request for kWallTimeLimit once `seconds` of wall time have passed.
void set_wall_time_limit(double seconds);
/// This rank's request: 0 for none, a signal number, or kWallTimeLimit. Cheap (once a step).
int local_stop_request();

/// "SIGTERM", "SIGINT", "SIGUSR1", "the wall-time limit" (or "signal N").
std::string stop_reason(int code);
/// The exit code of a run that stopped for `code`: 0 for SIGUSR1 (a scheduler's warning) and
/// the wall-time limit, 128 + signal otherwise.
int stop_exit_code(int code);

/// Parses a duration for --max-wall-time: seconds ("90", "90s"), minutes ("30m"), hours
/// ("2h"), or H:MM:SS / MM:SS as a batch system writes them. Throws InputError naming
/// --max-wall-time and what was expected.
double parse_duration_s(const std::string& text);

}  // namespace grainflow
