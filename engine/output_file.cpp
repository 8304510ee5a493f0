#include "engine/output_file.hpp"

#include <cerrno>
#include <cstring>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"

namespace grainflow {

OutputFile::~OutputFile() {
  if (file_) std::fclose(file_);
}

void OutputFile::open(MPI_Comm comm) {
  if (is_root(comm)) {
    if (file_) std::fclose(file_);
    file_ = std::fopen(path_.c_str(), "w");
    if (!file_) error_ = std::strerror(errno);
  }
  check(comm);
}

void OutputFile::write(const std::string& text) {
  if (!file_ || !error_.empty()) return;
  errno = 0;
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0)
    error_ = errno ? std::strerror(errno) : "the write failed";
}

void OutputFile::check(MPI_Comm comm) {
  const std::string reason = error_;
  error_.clear();
  comm::throw_together(
      reason.empty()
          ? comm::Failure{}
          : comm::Failure{kExitRunFailure, "cannot write " + path_.string() + ": " + reason},
      comm);
}

}  // namespace grainflow
