#include "insitu/offscreen_display.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <optional>
#include <thread>
#include <vector>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"
#include "insitu/program_path.hpp"

namespace grainflow::insitu {
namespace {

constexpr int kDisplayFd = 3;  // where Xvfb finds the pipe it reports its display number on
constexpr int kStartTimeoutMs = 20000;

struct Started {
  int display = -1;
  std::string lifeline;  // the FIFO every rank of the node holds open until it exits
  std::string failure;
};

// Closes every descriptor from `first` up (MPI's sockets, the pipes to mpirun), so that the
// helper processes hold nothing of the rank's.
void close_from(int first) {
  close_range(static_cast<unsigned>(first), ~0U, 0);
}

void redirect_stdio(const char* log) {
  const int null_fd = open("/dev/null", O_RDWR);
  if (null_fd >= 0) dup2(null_fd, 0);
  const int log_fd = log != nullptr ? open(log, O_WRONLY | O_CREAT | O_APPEND, 0644) : null_fd;
  if (log_fd >= 0) {
    dup2(log_fd, 1);
    dup2(log_fd, 2);
  }
}

// The FIFO the node's ranks hold open while they live (see start_xvfb), in a directory of its
// own under /tmp.
struct Lifeline {
  std::string dir;
  std::string fifo;
};

// Makes the lifeline; empty on success, else what failed.
std::string make_lifeline(Lifeline& l) {
  char dir_template[] = "/tmp/grainflow-xvfb-XXXXXX";
  if (mkdtemp(dir_template) == nullptr) return "cannot create a directory in /tmp";
  l.dir = dir_template;
  l.fifo = l.dir + "/alive";
  if (mkfifo(l.fifo.c_str(), 0600) != 0) {
    rmdir(l.dir.c_str());
    return "cannot create a FIFO in " + l.dir;
  }
  return {};
}

void remove_lifeline(const Lifeline& l) {
  unlink(l.fifo.c_str());
  rmdir(l.dir.c_str());
}

// In the server's child of the keeper: becomes Xvfb, reporting its display on `display_fd`.
// Async-signal-safe calls only (the process forked from a rank).
[[noreturn]] void become_server(const std::filesystem::path& xvfb, char* const* argv,
                                int display_fd, const char* log, pid_t keeper) {
  prctl(PR_SET_PDEATHSIG, SIGTERM);
  if (getppid() != keeper) _exit(1);
  if (display_fd == kDisplayFd) {
    fcntl(kDisplayFd, F_SETFD, 0);
  } else if (dup2(display_fd, kDisplayFd) < 0) {
    _exit(126);
  }
  redirect_stdio(log);
  close_from(kDisplayFd + 1);
  execv(xvfb.c_str(), argv);
  _exit(127);
}

// In the keeper, forked from a rank: starts the server, waits until every rank of the node
// has closed the lifeline (by exiting), then stops the server and removes the lifeline.
// Async-signal-safe calls only.
[[noreturn]] void become_keeper(const std::filesystem::path& xvfb, char* const* argv,
                                int display_fd, const char* log, const Lifeline& lifeline) {
  setsid();  // not in the ranks' process group: a signal meant for them does not reach it
  const pid_t keeper = getpid();
  const pid_t server = fork();
  if (server == 0) become_server(xvfb, argv, display_fd, log, keeper);
  redirect_stdio(nullptr);
  close_from(3);
  if (server > 0) {
    const int alive = open(lifeline.fifo.c_str(), O_RDONLY);  // waits for the first rank
    char byte = 0;
    while (alive >= 0) {
      const ssize_t n = read(alive, &byte, 1);
      if (n == 0 || (n < 0 && errno != EINTR)) break;  // every rank of the node has exited
    }
    kill(server, SIGTERM);
    waitpid(server, nullptr, 0);
  }
  remove_lifeline(lifeline);
  _exit(0);
}

// The display number Xvfb writes on `fd` (a line), or -1 when it wrote none in time or
// exited first.
int read_display_number(int fd) {
  std::string reply;
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(kStartTimeoutMs);
  while (reply.find('\n') == std::string::npos) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                          deadline - std::chrono::steady_clock::now())
                          .count();
    if (left <= 0) break;
    pollfd p{fd, POLLIN, 0};
    const int ready = poll(&p, 1, static_cast<int>(left));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) break;
    char buffer[64];
    const ssize_t n = read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF: the server exited
    reply.append(buffer, static_cast<std::size_t>(n));
  }
  if (reply.find('\n') == std::string::npos) return -1;
  try {
    return std::stoi(reply);
  } catch (const std::exception&) {
    return -1;
  }
}

// Opens and closes the lifeline once, so that the keeper of a server that did not start stops
// it and cleans up.
void release_lifeline(const std::string& fifo) {
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = open(fifo.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) {
      close(fd);
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

// Starts Xvfb under a small keeper process. The server must outlive every rank of the node:
// ParaView keeps its X connection until the process exits (a static window singleton closes
// it), and a rank whose server vanished first dies in Xlib's I/O error handler. So the keeper
// waits on a FIFO that every rank of the node holds open for writing and never closes: the
// kernel closes it when the last rank exits, however it ends, and the keeper then stops the
// server. Xvfb picks a free display number itself (-displayfd), so no other server can take it
// between choosing and starting. The server also dies with its keeper (PR_SET_PDEATHSIG).
Started start_xvfb(const std::filesystem::path& xvfb, std::array<int, 2> screen,
                   const std::filesystem::path& log_file) {
  Started s;
  // Everything the children need is prepared before fork(): they may only make
  // async-signal-safe calls.
  std::vector<std::string> args = {
      "Xvfb", "-displayfd", std::to_string(kDisplayFd), "-screen", "0",
      std::to_string(screen[0]) + "x" + std::to_string(screen[1]) + "x24",
      // No reset when the last client leaves: a rank connecting
      // during a reset is refused.
      "-noreset", "-nolisten", "tcp"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string log = log_file.string();
  Lifeline lifeline;
  s.failure = make_lifeline(lifeline);
  if (!s.failure.empty()) return s;
  int fds[2];
  if (pipe2(fds, O_CLOEXEC) != 0) {
    remove_lifeline(lifeline);
    s.failure = "cannot create a pipe";
    return s;
  }
  const pid_t keeper = fork();
  if (keeper < 0) {
    close(fds[0]);
    close(fds[1]);
    remove_lifeline(lifeline);
    s.failure = "cannot fork";
    return s;
  }
  if (keeper == 0) become_keeper(xvfb, argv.data(), fds[1], log.c_str(), lifeline);
  close(fds[1]);
  s.display = read_display_number(fds[0]);
  close(fds[0]);
  s.lifeline = lifeline.fifo;
  if (s.display < 0) {
    s.failure = xvfb.string() + " did not start within " + std::to_string(kStartTimeoutMs / 1000) +
                " s (its messages are in " + log + ")";
    release_lifeline(lifeline.fifo);
  }
  return s;
}

// Opens the node's lifeline for writing and keeps it open for the rest of the process (see
// start_xvfb). The keeper may not have opened its end yet: retry for a while.
bool hold_lifeline(const std::string& fifo) {
  for (int attempt = 0; attempt < 200; ++attempt) {
    const int fd = open(fifo.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd >= 0) return true;  // deliberately never closed
    if (errno != ENXIO && errno != EINTR) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

bool has_display() {
  const char* d = std::getenv("DISPLAY");
  return d != nullptr && d[0] != '\0';
}

// What the node's lowest rank decided (see node_display).
struct NodeDisplay {
  int display = -1;  // -1: use the DISPLAY set; >= 0: our Xvfb's; -2: failed
  std::string failure;
};

// On the node's lowest rank: an Xvfb started when no DISPLAY is set.
NodeDisplay start_display(std::array<int, 2> image_size, const std::filesystem::path& log_dir,
                          std::string& lifeline) {
  NodeDisplay d;
  if (has_display()) return d;
  const std::optional<std::filesystem::path> xvfb = find_on_path("Xvfb");
  if (!xvfb) {
    d.failure =
        "this ParaView renders only through X (it has neither OSMesa nor EGL), DISPLAY is not "
        "set, and Xvfb was not found on PATH. Install Xvfb (Debian: apt-get install xvfb), run "
        "under xvfb-run -a -s \"-screen 0 1280x1024x24 -noreset\", or use a ParaView built "
        "with OSMesa or EGL";
  } else {
    const std::array<int, 2> screen{std::max(1280, image_size[0]), std::max(1024, image_size[1])};
    const Started s = start_xvfb(*xvfb, screen, log_dir / "xvfb.log");
    d.failure = s.failure;
    d.display = s.display;
    lifeline = s.lifeline;
  }
  if (!d.failure.empty()) d.display = -2;
  return d;
}

// Collective over `comm`: the node's decision on every rank of the node, each of which then
// holds the server's lifeline before any may go on (and exit).
NodeDisplay node_display(std::array<int, 2> image_size, const std::filesystem::path& log_dir,
                         MPI_Comm comm) {
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm node = MPI_COMM_NULL;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, rank, MPI_INFO_NULL, &node);
  int node_rank = 0;
  MPI_Comm_rank(node, &node_rank);
  NodeDisplay d;
  std::string lifeline;
  if (node_rank == 0) d = start_display(image_size, log_dir, lifeline);
  d.display = comm::broadcast(d.display, 0, node);
  d.failure = comm::broadcast(d.failure, 0, node);
  lifeline = comm::broadcast(lifeline, 0, node);
  int held = d.display >= 0 ? (hold_lifeline(lifeline) ? 1 : 0) : 1;
  MPI_Allreduce(MPI_IN_PLACE, &held, 1, MPI_INT, MPI_MIN, node);
  MPI_Comm_free(&node);
  if (!held) {
    d.display = -2;
    d.failure = "cannot open the Xvfb keeper's FIFO " + lifeline;
  }
  return d;
}

}  // namespace

OffscreenDisplay::OffscreenDisplay(const std::string& backend, std::array<int, 2> image_size,
                                   const std::filesystem::path& log_dir, const std::string& context,
                                   MPI_Comm comm) {
  if (backend == "OSMesa") {
    description_ = "OSMesa (software rendering into memory, no X server needed)";
    return;
  }
  if (backend == "EGL") {
    description_ = "EGL (GPU rendering without a window, no X server needed)";
    return;
  }

  // X: one decision per node, taken by the node's lowest rank, so that every rank of a node
  // renders through the same server.
  const NodeDisplay node = node_display(image_size, log_dir, comm);
  const int display = node.display;
  const std::string& failure = node.failure;

  // The first node that failed speaks for all; every rank stops with its message.
  comm::throw_together(
      display == -2 ? comm::Failure{kExitBadInput, context + ": in-situ rendering: " + failure}
                    : comm::Failure{},
      comm);

  if (display >= 0) {
    std::string name = ":";  // (not ":" + ..., which GCC 12 warns about wrongly: -Wrestrict)
    name += std::to_string(display);
    setenv("DISPLAY", name.c_str(), 1);
  }
  // Rank 0's node speaks for the run (nodes decide alike unless their environments differ).
  const int root_display = comm::broadcast(display, 0, comm);
  const char* current = std::getenv("DISPLAY");
  description_ = root_display >= 0
                     ? "X on a private Xvfb at DISPLAY=" + std::string(current ? current : "") +
                           " started by grainflow (DISPLAY was not set; one per node, stopped "
                           "when the node's last rank exits); off-screen windows"
                     : "X on the existing DISPLAY=" + std::string(current ? current : "") +
                           "; off-screen windows, nothing is shown";
}

}  // namespace grainflow::insitu
