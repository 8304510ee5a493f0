#pragma once
// Reading back the CSV files the engine writes, for tests.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace grainflow::testing {

using CsvRow = std::vector<std::string>;

/// Every line of `file`, split at commas (the engine writes no quoted fields).
inline std::vector<CsvRow> read_csv(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::vector<CsvRow> rows;
  for (std::string line; std::getline(in, line);) {
    CsvRow row;
    std::stringstream fields(line);
    for (std::string field; std::getline(fields, field, ',');) row.push_back(field);
    rows.push_back(row);
  }
  return rows;
}

/// A path in GoogleTest's temporary directory.
inline std::filesystem::path temp_file(const std::string& name) {
  return std::filesystem::path(::testing::TempDir()) / name;
}

}  // namespace grainflow::testing
