# The DEM engine: MPI and Eigen only, no VTK/ParaView.
find_package(toml11 REQUIRED)

add_library(grainflow_engine
  case_reader.cpp
  case_reader_materials.cpp
  case_text_limits.cpp
  cell_grid.cpp
  checkpoint.cpp
  checkpoint_attributes.cpp
  checkpoint_checksum.cpp
  checkpoint_compatibility.cpp
  checkpoint_series.cpp
  checkpoint_writer.cpp
  communicator.cpp
  contact_forces.cpp
  contact_history.cpp
  contact_model.cpp
  decomposition.cpp
  diagnostics.cpp
  discharge.cpp
  exchange.cpp
  filling.cpp
  grid_region.cpp
  hopper_geometry.cpp
  initial_overlap.cpp
  integrator.cpp
  lammps_data.cpp
  load_balance.cpp
  material.cpp
  memory_usage.cpp
  displacements.cpp
  neighbor_list.cpp
  output_file.cpp
  particle_generator.cpp
  particle_store.cpp
  memory_peak_sum.cpp
  phase_clock.cpp
  progress_log.cpp
  reference_lattice.cpp
  run.cpp
  scratch_block.cpp
  simulation.cpp
  stl_reader.cpp
  stop_request.cpp
  wall_index.cpp
  walls.cpp
)
target_include_directories(grainflow_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(grainflow_engine PUBLIC MPI::MPI_CXX Eigen3::Eigen)
# The case reader parses TOML; no engine header exposes toml11.
target_link_libraries(grainflow_engine PRIVATE toml11::toml11)
# Checkpoints: parallel HDF5, and the Open MPI build of it, which ParaView links too (a process
# must not load two HDF5 libraries). No engine header exposes hdf5.h.
set(HDF5_PREFER_PARALLEL TRUE)
find_package(HDF5 REQUIRED COMPONENTS C)
if(NOT HDF5_IS_PARALLEL)
  # A serial HDF5 stays cached once found (ParaView's configuration finds one without a
  # preference): forget it and look once more, preferring the parallel build.
  get_cmake_property(_grainflow_cache CACHE_VARIABLES)
  list(FILTER _grainflow_cache INCLUDE REGEX "^HDF5_")
  foreach(_grainflow_var IN LISTS _grainflow_cache)
    unset(${_grainflow_var} CACHE)
  endforeach()
  get_cmake_property(_grainflow_vars VARIABLES)
  list(FILTER _grainflow_vars INCLUDE REGEX "^HDF5_")
  list(REMOVE_ITEM _grainflow_vars HDF5_PREFER_PARALLEL)
  foreach(_grainflow_var IN LISTS _grainflow_vars)
    unset(${_grainflow_var})
  endforeach()
  find_package(HDF5 REQUIRED COMPONENTS C)
endif()
if(NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "grainflow needs the parallel (MPI) build of HDF5, but the HDF5 found "
    "(${HDF5_C_INCLUDE_DIRS}) is serial. On Debian install libhdf5-openmpi-dev, or point "
    "HDF5_C_COMPILER_EXECUTABLE at a parallel HDF5's h5pcc.")
endif()
# The variables, not HDF5::HDF5: that target keeps what the first search found.
target_include_directories(grainflow_engine SYSTEM PRIVATE ${HDF5_INCLUDE_DIRS})
target_compile_definitions(grainflow_engine PRIVATE ${HDF5_DEFINITIONS})
target_link_libraries(grainflow_engine PRIVATE ${HDF5_LIBRARIES})
# OMPI_SKIP_MPICXX: the deprecated MPI C++ bindings are not used and do not compile warning-free.
target_compile_definitions(grainflow_engine PUBLIC GRAINFLOW_VERSION="${PROJECT_VERSION}"
                                                   OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
