# The DEM engine: MPI and Eigen only, no VTK/ParaView.
find_package(toml11 REQUIRED)

add_library(grainflow_engine
  case_reader.cpp
  cell_grid.cpp
  contact_forces.cpp
  contact_history.cpp
  contact_model.cpp
  decomposition.cpp
  diagnostics.cpp
  discharge.cpp
  exchange.cpp
  hopper_geometry.cpp
  integrator.cpp
  load_balance.cpp
  material.cpp
  particle_generator.cpp
  particle_store.cpp
  progress_log.cpp
  run.cpp
  simulation.cpp
  stl_reader.cpp
  wall_index.cpp
  walls.cpp
)
target_include_directories(grainflow_engine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(grainflow_engine PUBLIC MPI::MPI_CXX Eigen3::Eigen)
# The case reader parses TOML; no engine header exposes toml11.
target_link_libraries(grainflow_engine PRIVATE toml11::toml11)
# OMPI_SKIP_MPICXX: the deprecated MPI C++ bindings are not used and do not compile warning-free.
target_compile_definitions(grainflow_engine PUBLIC GRAINFLOW_VERSION="${PROJECT_VERSION}"
                                                   OMPI_SKIP_MPICXX=1 MPICH_SKIP_MPICXX=1)
