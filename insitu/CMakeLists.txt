# The grainflow program, and (GRAINFLOW_INSITU=ON) the ParaView Catalyst layer it couples in.
find_package(CLI11 REQUIRED)

add_executable(grainflow grainflow_main.cpp)
target_link_libraries(grainflow PRIVATE grainflow_engine CLI11::CLI11)

if(GRAINFLOW_INSITU)
  # ParaView 5.11 + its bundled VTK; defines the INTERFACE target grainflow_catalyst_deps that all
  # in-situ code links. VTK/ParaView headers stay in insitu/*.cpp (and the internal
  # catalyst_channels.hpp), never in engine/ or in catalyst_adaptor.hpp.
  include(${PROJECT_SOURCE_DIR}/cmake/GrainflowParaView.cmake)
  # The adaptor runs Python of its own (script_errors.cpp: Catalyst reports neither a script's
  # errors nor ParaView's failed writes).
  find_package(VTK REQUIRED COMPONENTS PythonInterpreter)

  add_library(grainflow_insitu STATIC
    catalyst_adaptor.cpp
    catalyst_channels.cpp
    movie.cpp
    offscreen_display.cpp
    program_path.cpp
    script_errors.cpp
    vtk_error_capture.cpp)
  target_link_libraries(grainflow_insitu
    PUBLIC grainflow_engine
    PRIVATE grainflow_catalyst_deps VTK::PythonInterpreter)
  # The built-in pipelines (layers, decomposition, extracts) are read from the source tree;
  # GRAINFLOW_PIPELINE_DIR in the environment overrides it at run time.
  target_compile_definitions(grainflow_insitu PRIVATE
    GRAINFLOW_PIPELINE_DIR="${PROJECT_SOURCE_DIR}/pipelines")

  target_link_libraries(grainflow PRIVATE grainflow_insitu)
  target_compile_definitions(grainflow PRIVATE GRAINFLOW_HAVE_INSITU=1)
endif()
