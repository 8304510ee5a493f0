#pragma once
// The attributes of a checkpoint's root group (docs/checkpoint.md, "Attributes"): its format
// and version, and the CheckpointMeta they record, written and read.
#include <cstdint>

#include <hdf5.h>

#include "engine/checkpoint.hpp"
#include "engine/hdf5_io.hpp"

namespace grainflow::checkpoint_detail {

/// Identifies a grainflow checkpoint among HDF5 files; the version says which layout it has.
inline constexpr char kFormat[] = "grainflow checkpoint";

/// Writes every attribute of `meta` (of the current version) and the checksum on `root`.
void write_meta(hid_t root, const CheckpointMeta& meta, std::uint64_t checksum);

/// The layout version of a grainflow checkpoint this reader reads; throws hdf5::Refusal for
/// any other file or version.
std::int64_t readable_version(const hdf5::AttributeReader& attributes);

/// Every attribute but the format and version (which readable_version checked) of a file of
/// `version`; those its version lacks as the engine of that version ran. settled_time_s may
/// come back as NaN: the checksum covers what is stored, the caller then reads NaN as "none".
/// Throws hdf5::Refusal.
CheckpointMeta read_meta(const hdf5::AttributeReader& attributes, std::int64_t version);

}  // namespace grainflow::checkpoint_detail
