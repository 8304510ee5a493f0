# Instruction set of the build. The contact law is a chain of multiply-adds: fused (FMA, in
# x86-64-v3) the step takes about a fifth fewer instructions, and with AVX-512 (x86-64-v4) the
# law evaluates eight contacts at once instead of four (engine/lanes, docs/performance.md).
# "auto" uses the highest of the two that the machine that builds has, so a binary built here
# runs here; choose GRAINFLOW_ARCH=none (the compiler's baseline) or x86-64-v3 to build for
# older nodes than the build machine.
set(GRAINFLOW_ARCH "auto" CACHE STRING "auto, none, or a -march value (x86-64-v3, native, ...)")

if(GRAINFLOW_ARCH STREQUAL "auto")
  set(grainflow_arch none)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$" AND NOT CMAKE_CROSSCOMPILING
     AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    foreach(level x86-64-v4 x86-64-v3)
      string(REPLACE "-" "_" tag ${level})
      try_run(grainflow_${tag}_runs grainflow_${tag}_compiles ${CMAKE_BINARY_DIR}/arch_check
              ${CMAKE_CURRENT_LIST_DIR}/x86_64_level_check.cpp
              COMPILE_DEFINITIONS "-DGRAINFLOW_LEVEL=\"${level}\"")
      if(grainflow_${tag}_compiles AND grainflow_${tag}_runs EQUAL 0)
        set(grainflow_arch ${level})
        break()
      endif()
    endforeach()
  endif()
else()
  set(grainflow_arch ${GRAINFLOW_ARCH})
endif()

if(NOT grainflow_arch STREQUAL "none")
  # ISO C++ mode turns contraction off; with FMA available it is what pays.
  add_compile_options(-march=${grainflow_arch} -ffp-contract=fast)
endif()
message(STATUS "grainflow: instruction set ${grainflow_arch} (GRAINFLOW_ARCH=${GRAINFLOW_ARCH})")

# Code placement: every function starts on a 64-byte line, where the instruction fetch starts.
# Without it, the pair loop's speed hung on where unrelated code pushed it: removing the
# canonical sort from the neighbour list moved the force phase by 16 % with its instructions
# unchanged (docs/performance.md, twenty-first round).
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  add_compile_options(-falign-functions=64)
endif()
