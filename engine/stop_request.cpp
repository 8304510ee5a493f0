#include "engine/stop_request.hpp"

#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <limits>
#include <string_view>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"

namespace grainflow {

namespace {

volatile std::sig_atomic_t signalled = 0;
bool has_deadline = false;
double deadline_s = 0;  // comm::wall_time_s()
int wall_request = 0;

void on_signal(int sig) {
  if (signalled != 0) {
    // Only async-signal-safe calls here.
    constexpr char kMessage[] = "grainflow: second signal, exiting at once without a checkpoint\n";
    [[maybe_unused]] const ssize_t n = write(STDERR_FILENO, kMessage, sizeof kMessage - 1);
    _exit(128 + sig);
  }
  signalled = sig;
}

}  // namespace

void install_stop_handlers() {
  struct sigaction action {};
  action.sa_handler = on_signal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESTART;  // MPI's and the file system's calls go on
  for (const int sig : {SIGTERM, SIGINT, SIGUSR1}) sigaction(sig, &action, nullptr);
}

void set_wall_time_limit(double seconds) {
  has_deadline = true;
  deadline_s = comm::wall_time_s() + seconds;
}

int local_stop_request() {
  if (signalled != 0) return signalled;
  if (wall_request == 0 && has_deadline && comm::wall_time_s() >= deadline_s)
    wall_request = kWallTimeLimit;
  return wall_request;
}

std::string stop_reason(int code) {
  switch (code) {
    case SIGTERM:
      return "SIGTERM";
    case SIGINT:
      return "SIGINT";
    case SIGUSR1:
      return "SIGUSR1";
    case kWallTimeLimit:
      return "the wall-time limit (--max-wall-time)";
    default:
      return "signal " + std::to_string(code);
  }
}

int stop_exit_code(int code) {
  if (code == SIGUSR1 || code == kWallTimeLimit) return kExitSuccess;
  return 128 + code;
}

double parse_duration_s(const std::string& text) {
  const auto refuse = [&]() -> double {
    throw InputError("--max-wall-time " + text +
                     ": expected a positive duration: seconds (90 or 90s), minutes (30m), hours "
                     "(2h), or H:MM:SS / MM:SS");
  };
  if (text.empty()) return refuse();
  double total = 0;
  std::string_view rest = text;
  if (rest.find(':') != std::string_view::npos) {
    // H:MM:SS or MM:SS: whole numbers, minutes and seconds below 60 after the first field.
    int fields = 0;
    while (!rest.empty()) {
      const std::size_t colon = rest.find(':');
      const std::string_view field = rest.substr(0, colon);
      if (field.empty() || field.size() > 9 ||
          field.find_first_not_of("0123456789") != std::string_view::npos)
        return refuse();
      const double v = std::stod(std::string(field));
      if (fields > 0 && v >= 60) return refuse();
      total = total * 60 + v;
      ++fields;
      if (colon == std::string_view::npos) break;
      rest.remove_prefix(colon + 1);
      if (rest.empty()) return refuse();
    }
    if (fields > 3) return refuse();
  } else {
    double unit = 1;
    const char last = rest.back();
    if (last == 's' || last == 'm' || last == 'h') {
      unit = last == 's' ? 1 : last == 'm' ? 60 : 3600;
      rest.remove_suffix(1);
    }
    if (rest.empty() || rest.find_first_not_of("0123456789.") != std::string_view::npos)
      return refuse();
    std::size_t used = 0;
    try {
      total = std::stod(std::string(rest), &used) * unit;
    } catch (const std::exception&) {
      return refuse();
    }
    if (used != rest.size()) return refuse();
  }
  if (!(total > 0) || total > 1e9) return refuse();
  return total;
}

}  // namespace grainflow
