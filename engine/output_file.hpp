#pragma once
// A text output file (a CSV) that rank 0 writes and every rank answers for: a failed write
// (a full disk, a file system gone read-only) stops every rank together, naming the file.
#include <cstdio>
#include <filesystem>
#include <string>

#include <mpi.h>

namespace grainflow {

class OutputFile {
 public:
  explicit OutputFile(std::filesystem::path path) : path_(std::move(path)) {}
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  const std::filesystem::path& path() const { return path_; }
  /// Collective: rank 0 creates (or truncates) the file; every rank throws RunError together
  /// when it cannot.
  void open(MPI_Comm comm);
  /// Rank 0: appends `text` and flushes it (a killed run keeps what it wrote); a failure is
  /// kept for check(). Does nothing on the other ranks.
  void write(const std::string& text);
  /// Collective: every rank throws RunError naming the file and the reason when a write on
  /// rank 0 failed since the last check.
  void check(MPI_Comm comm);

 private:
  std::filesystem::path path_;
  std::FILE* file_ = nullptr;  // rank 0 only
  std::string error_;
};

}  // namespace grainflow
