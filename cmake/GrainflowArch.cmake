# Instruction set of the build. The contact law is a chain of multiply-adds: fused (FMA, in
# x86-64-v3) the step takes about a fifth fewer instructions (docs/performance.md). "auto" uses
# x86-64-v3 when the machine that builds has it, so a binary built here runs here; choose
# GRAINFLOW_ARCH=none (the compiler's baseline) to build for older nodes than the build machine.
set(GRAINFLOW_ARCH "auto" CACHE STRING "auto, none, or a -march value (x86-64-v3, native, ...)")

if(GRAINFLOW_ARCH STREQUAL "auto")
  set(grainflow_arch none)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT CMAKE_CROSSCOMPILING
     AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    try_run(grainflow_v3_runs grainflow_v3_compiles ${CMAKE_BINARY_DIR}/arch_check
            ${CMAKE_CURRENT_LIST_DIR}/x86_64_v3_check.cpp)
    if(grainflow_v3_compiles AND grainflow_v3_runs EQUAL 0)
      set(grainflow_arch x86-64-v3)
    endif()
  endif()
else()
  set(grainflow_arch ${GRAINFLOW_ARCH})
endif()

if(NOT grainflow_arch STREQUAL "none")
  # ISO C++ mode turns contraction off; with FMA available it is what pays.
  add_compile_options(-march=${grainflow_arch} -ffp-contract=fast)
endif()
message(STATUS "grainflow: instruction set ${grainflow_arch} (GRAINFLOW_ARCH=${GRAINFLOW_ARCH})")
