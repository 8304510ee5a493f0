#pragma once
// The HDF5 layer of the checkpoints: owned identifiers, failures as exceptions with HDF5's own
// reason, MPI-IO file access and collective transfers, typed row-wise datasets of a parallel file
// (each rank its rows) and attributes. Internal to the engine: only the checkpoint's sources
// include it (it brings in hdf5.h, which no public engine header does).
#include <hdf5.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <mpi.h>

#include "engine/vec3.hpp"

namespace grainflow::hdf5 {

/// A reason, without the file name, that a file cannot be read or written.
class Refusal : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// ---------------------------------------------------------------------------------------------
// HDF5 plumbing.

/// Turns off HDF5's printing of its error stack (a failure gives one message, ours) and
/// restores whatever handler was installed before, for other HDF5 users in the process.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() {
    if (restore_) H5Eset_auto2(H5E_DEFAULT, func_, data_);
  }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

  /// HDF5 1.10 leaks a file in which it met a damaged object header (HDFGroup/hdf5#3790, fixed
  /// in 1.14.5) and then prints "HDF5: infinite loop closing library" at exit, after our clean
  /// message, unless printing is off. The leak is bounded, so printing stays off from then on.
  void stay_quiet() { restore_ = false; }

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
  bool restore_ = true;
};

// HDF5 failures seen by this thread; a reader's QuietHdf5 may stay quiet after one.
inline thread_local long hdf5_failures = 0;

// The innermost description on HDF5's error stack (where the failure was detected).
inline std::string hdf5_reason() {
  ++hdf5_failures;
  std::string reason;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_UPWARD,
      [](unsigned n, const H5E_error2_t* err, void* out) -> herr_t {
        if (n == 0 && err->desc) *static_cast<std::string*>(out) = err->desc;
        return 0;
      },
      &reason);
  H5Eclear2(H5E_DEFAULT);
  return reason.empty() ? "HDF5 gave no reason" : reason;
}

/// Owns one HDF5 identifier and closes it with the matching H5?close.
class Hid {
 public:
  Hid() = default;
  Hid(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Hid(Hid&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  Hid& operator=(Hid&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, -1);
      close_ = o.close_;
    }
    return *this;
  }
  Hid(const Hid&) = delete;
  Hid& operator=(const Hid&) = delete;
  ~Hid() { reset(); }

  hid_t get() const { return id_; }
  /// Closes now; false if closing failed (for a file: its last writes did not make it).
  bool reset() {
    herr_t r = 0;
    if (id_ >= 0 && close_) r = close_(id_);
    id_ = -1;
    return r >= 0;
  }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// Prefix for failures of HDF5 calls; set per direction (reading: the file is damaged).
using Context = const char*;
inline constexpr Context kReading = "truncated or damaged: ";
inline constexpr Context kWriting = "";

inline Hid checked(hid_t id, herr_t (*close)(hid_t), Context context, const std::string& what) {
  if (id < 0) throw Refusal(context + what + ": " + hdf5_reason());
  return Hid(id, close);
}
inline void check(herr_t status, Context context, const std::string& what) {
  if (status < 0) throw Refusal(context + what + ": " + hdf5_reason());
}

inline Hid file_access(MPI_Comm comm, Context context) {
  Hid fapl = checked(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, context, "file access properties");
  check(H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL), context, "MPI-IO file access");
  return fapl;
}

inline Hid collective_transfer(Context context) {
  Hid dxpl = checked(H5Pcreate(H5P_DATASET_XFER), H5Pclose, context, "transfer properties");
  check(H5Pset_dxpl_mpio(dxpl.get(), H5FD_MPIO_COLLECTIVE), context, "collective transfer");
  return dxpl;
}

/// How one element type is stored: its type in the file, in memory, and doubles per row.
template <class T>
struct Stored;
template <>
struct Stored<std::uint64_t> {
  static hid_t file() { return H5T_STD_U64LE; }
  static hid_t memory() { return H5T_NATIVE_UINT64; }
  static constexpr hsize_t kColumns = 1;
  static constexpr const char* kName = "uint64 little-endian";
};
template <>
struct Stored<double> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr hsize_t kColumns = 1;
  static constexpr const char* kName = "float64 little-endian";
};
template <>
struct Stored<std::int32_t> {
  static hid_t file() { return H5T_STD_I32LE; }
  static hid_t memory() { return H5T_NATIVE_INT32; }
  static constexpr hsize_t kColumns = 1;
  static constexpr const char* kName = "int32 little-endian";
};
template <>
struct Stored<std::uint32_t> {
  static hid_t file() { return H5T_STD_U32LE; }
  static hid_t memory() { return H5T_NATIVE_UINT32; }
  static constexpr hsize_t kColumns = 1;
  static constexpr const char* kName = "uint32 little-endian";
};
template <>
struct Stored<std::uint8_t> {
  static hid_t file() { return H5T_STD_U8LE; }
  static hid_t memory() { return H5T_NATIVE_UINT8; }
  static constexpr hsize_t kColumns = 1;
  static constexpr const char* kName = "uint8";
};
template <>
struct Stored<Vec3> {
  static hid_t file() { return H5T_IEEE_F64LE; }
  static hid_t memory() { return H5T_NATIVE_DOUBLE; }
  static constexpr hsize_t kColumns = 3;
  static constexpr const char* kName = "float64 little-endian";
};

/// This rank's rows [offset, offset + count) of a dataset of `total` rows.
struct Rows {
  hsize_t total = 0;
  hsize_t offset = 0;
  hsize_t count = 0;
};

// Selects this rank's rows in the file and a matching memory space. An empty share selects
// nothing (the transfer is collective, so every rank takes part even with no data).
inline std::pair<Hid, Hid> select_rows(hid_t dataset, hsize_t columns, const Rows& rows,
                                       Context context, const std::string& name) {
  Hid file_space = checked(H5Dget_space(dataset), H5Sclose, context, name + ": dataspace");
  const int rank = columns == 1 ? 1 : 2;
  const std::array<hsize_t, 2> memory_dims = {std::max<hsize_t>(rows.count, 1), columns};
  Hid memory_space = checked(H5Screate_simple(rank, memory_dims.data(), nullptr), H5Sclose, context,
                             name + ": memory dataspace");
  if (rows.count == 0) {
    check(H5Sselect_none(file_space.get()), context, name + ": empty selection");
    check(H5Sselect_none(memory_space.get()), context, name + ": empty selection");
  } else {
    const std::array<hsize_t, 2> start = {rows.offset, 0};
    const std::array<hsize_t, 2> count = {rows.count, columns};
    check(H5Sselect_hyperslab(file_space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                              nullptr),
          context, name + ": selection");
  }
  return {std::move(file_space), std::move(memory_space)};
}

// A failed collective write (a full disk: the failing rank's own rows) is noted, not thrown:
// the failing rank must still make every later collective call of the file, or the others wait
// for it forever. The first such failure is thrown once the file is closed.
inline void defer(herr_t status, std::string& late, const std::string& what) {
  if (status < 0 && late.empty()) late = what + ": " + hdf5_reason();
}

template <class T>
inline void write_rows(hid_t group, const std::string& path, const char* name, const T* data,
                       const Rows& rows, hid_t dcpl, hid_t dxpl, std::string& late) {
  const hsize_t columns = Stored<T>::kColumns;
  const std::array<hsize_t, 2> dims = {rows.total, columns};
  Hid space = checked(H5Screate_simple(columns == 1 ? 1 : 2, dims.data(), nullptr), H5Sclose,
                      kWriting, path + ": dataspace");
  Hid dataset = checked(
      H5Dcreate2(group, name, Stored<T>::file(), space.get(), H5P_DEFAULT, dcpl, H5P_DEFAULT),
      H5Dclose, kWriting, "cannot create dataset " + path);
  // No transfer at all into a dataset of no elements (its storage has no address); every rank
  // knows the total, so every rank skips it.
  if (rows.total != 0) {
    auto [file_space, memory_space] = select_rows(dataset.get(), columns, rows, kWriting, path);
    // A valid pointer even for an empty share: HDF5 checks the buffer before the selection.
    static const double kNothing = 0;
    const void* buffer = rows.count ? static_cast<const void*>(data) : &kNothing;
    defer(H5Dwrite(dataset.get(), Stored<T>::memory(), memory_space.get(), file_space.get(), dxpl,
                   buffer),
          late, "cannot write dataset " + path);
  }
  defer(dataset.reset() ? 0 : -1, late, "cannot close dataset " + path);
}

template <class T>
inline void read_rows(hid_t dataset, const std::string& path, T* data, const Rows& rows,
                      hid_t dxpl) {
  if (rows.total == 0) return;  // as in write_rows
  auto [file_space, memory_space] = select_rows(dataset, Stored<T>::kColumns, rows, kReading, path);
  double nothing = 0;
  void* buffer = rows.count ? static_cast<void*>(data) : &nothing;
  check(H5Dread(dataset, Stored<T>::memory(), memory_space.get(), file_space.get(), dxpl, buffer),
        kReading, "cannot read dataset " + path);
}

// ---------------------------------------------------------------------------------------------
// Attributes (scalars and short arrays on the root group).

inline void write_attribute(hid_t object, const char* name, hid_t file_type, hid_t memory_type,
                            hsize_t n, const void* value) {
  Hid space = n == 0 ? checked(H5Screate(H5S_SCALAR), H5Sclose, kWriting, name)
                     : checked(H5Screate_simple(1, &n, nullptr), H5Sclose, kWriting, name);
  Hid attribute =
      checked(H5Acreate2(object, name, file_type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
              kWriting, std::string("cannot create attribute ") + name);
  check(H5Awrite(attribute.get(), memory_type, value), kWriting,
        std::string("cannot write attribute ") + name);
}
inline void write_int(hid_t object, const char* name, std::int64_t v, hid_t file_type) {
  write_attribute(object, name, file_type, H5T_NATIVE_INT64, 0, &v);
}
inline void write_uint64(hid_t object, const char* name, std::uint64_t v) {
  write_attribute(object, name, H5T_STD_U64LE, H5T_NATIVE_UINT64, 0, &v);
}
inline void write_double(hid_t object, const char* name, double v) {
  write_attribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 0, &v);
}
inline void write_vec3(hid_t object, const char* name, const Vec3& v) {
  write_attribute(object, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, 3, v.data());
}
inline void write_string(hid_t object, const char* name, const std::string& v) {
  Hid type = checked(H5Tcopy(H5T_C_S1), H5Tclose, kWriting, name);
  check(H5Tset_size(type.get(), v.size() + 1), kWriting, name);
  check(H5Tset_strpad(type.get(), H5T_STR_NULLTERM), kWriting, name);
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), kWriting, name);
  write_attribute(object, name, type.get(), type.get(), 0, v.c_str());
}

/// Reads attributes of one object, refusing (as damage) missing ones and ones of another kind.
class AttributeReader {
 public:
  explicit AttributeReader(hid_t object) : object_(object) {}

  bool exists(const char* name) const {
    const htri_t e = H5Aexists(object_, name);
    check(e, kReading, std::string("attribute ") + name);
    return e > 0;
  }

  std::int64_t integer(const char* name) const {
    std::int64_t v = 0;
    read(name, H5T_INTEGER, 1, H5T_NATIVE_INT64, &v);
    return v;
  }
  std::uint64_t uint64(const char* name) const {
    std::uint64_t v = 0;
    read(name, H5T_INTEGER, 1, H5T_NATIVE_UINT64, &v);
    return v;
  }
  double number(const char* name) const {
    double v = 0;
    read(name, H5T_FLOAT, 1, H5T_NATIVE_DOUBLE, &v);
    return v;
  }
  Vec3 vec3(const char* name) const {
    Vec3 v = Vec3::Zero();
    read(name, H5T_FLOAT, 3, H5T_NATIVE_DOUBLE, v.data());
    return v;
  }
  std::string text(const char* name) const {
    Hid attribute = open(name);
    Hid type = checked(H5Aget_type(attribute.get()), H5Tclose, kReading, name);
    if (H5Tget_class(type.get()) != H5T_STRING || H5Tis_variable_str(type.get()) != 0)
      throw Refusal(std::string(kReading) + "attribute '" + name +
                    "' is not a fixed-length string");
    require_points(attribute.get(), name, 1);
    const std::size_t size = H5Tget_size(type.get());
    std::string v(size, '\0');
    check(H5Aread(attribute.get(), type.get(), v.data()), kReading, name);
    v.resize(std::min(v.find('\0'), v.size()));
    return v;
  }

 private:
  Hid open(const char* name) const {
    if (!exists(name)) throw Refusal(std::string(kReading) + "no attribute '" + name + "'");
    return checked(H5Aopen(object_, name, H5P_DEFAULT), H5Aclose, kReading,
                   std::string("attribute ") + name);
  }
  static void require_points(hid_t attribute, const char* name, hssize_t n) {
    Hid space = checked(H5Aget_space(attribute), H5Sclose, kReading, name);
    if (H5Sget_simple_extent_npoints(space.get()) != n)
      throw Refusal(std::string(kReading) + "attribute '" + name + "' should hold " +
                    std::to_string(n) + " value" + (n == 1 ? "" : "s"));
  }
  void read(const char* name, H5T_class_t kind, hssize_t n, hid_t memory_type, void* out) const {
    Hid attribute = open(name);
    Hid type = checked(H5Aget_type(attribute.get()), H5Tclose, kReading, name);
    if (H5Tget_class(type.get()) != kind)
      throw Refusal(std::string(kReading) + "attribute '" + name + "' should be " +
                    (kind == H5T_INTEGER ? "an integer" : "a floating-point number"));
    require_points(attribute.get(), name, n);
    check(H5Aread(attribute.get(), memory_type, out), kReading, name);
  }

  hid_t object_;
};

inline std::string dims_text(const std::vector<hsize_t>& dims) {
  std::string s = "[";
  for (std::size_t k = 0; k < dims.size(); ++k) s += (k ? ", " : "") + std::to_string(dims[k]);
  return s + "]";
}

// Opens a dataset and refuses it unless it has exactly the type and shape this version writes.
template <class T>
inline Hid open_dataset(hid_t file, const std::string& path, hsize_t rows) {
  const htri_t exists = H5Lexists(file, path.c_str(), H5P_DEFAULT);
  if (exists <= 0) throw Refusal(std::string(kReading) + "no dataset " + path);
  Hid dataset = checked(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose, kReading,
                        "cannot open dataset " + path);
  Hid type = checked(H5Dget_type(dataset.get()), H5Tclose, kReading, path + ": type");
  if (H5Tequal(type.get(), Stored<T>::file()) <= 0)
    throw Refusal(std::string(kReading) + path + " is not " + Stored<T>::kName);
  Hid space = checked(H5Dget_space(dataset.get()), H5Sclose, kReading, path + ": dataspace");
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  if (rank > 0) H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  std::vector<hsize_t> expected = {rows};
  if (Stored<T>::kColumns != 1) expected.push_back(Stored<T>::kColumns);
  if (dims != expected)
    throw Refusal(std::string(kReading) + path + " has shape " + dims_text(dims) + ", expected " +
                  dims_text(expected));
  // Every row is written, contiguous and unfiltered, so the storage holds them all. A dataset
  // declared larger than its storage (never written: reads return fill values) would have the
  // reader allocate for rows that are not in the file.
  const hsize_t row_bytes = Stored<T>::kColumns * H5Tget_size(Stored<T>::file());
  const hsize_t stored = H5Dget_storage_size(dataset.get());
  if (rows > std::numeric_limits<hsize_t>::max() / row_bytes || stored != rows * row_bytes)
    throw Refusal(std::string(kReading) + path + " stores " + std::to_string(stored) +
                  " bytes, its " + std::to_string(rows) + " rows need " + std::to_string(rows) +
                  " x " + std::to_string(row_bytes));
  return dataset;
}

inline hsize_t rows_of(hid_t file, const std::string& path) {
  const htri_t exists = H5Lexists(file, path.c_str(), H5P_DEFAULT);
  if (exists <= 0) throw Refusal(std::string(kReading) + "no dataset " + path);
  Hid dataset = checked(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose, kReading,
                        "cannot open dataset " + path);
  Hid space = checked(H5Dget_space(dataset.get()), H5Sclose, kReading, path + ": dataspace");
  if (H5Sget_simple_extent_ndims(space.get()) < 1)
    throw Refusal(std::string(kReading) + path + " is not an array");
  hsize_t dims[H5S_MAX_RANK] = {};
  H5Sget_simple_extent_dims(space.get(), dims, nullptr);
  return dims[0];
}

}  // namespace grainflow::hdf5
