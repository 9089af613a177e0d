cmake_minimum_required(VERSION 3.22)
project(rfsurvey VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O2 -DNDEBUG")

option(RFS_BUILD_TESTS "Build the unit and integration tests" ON)
option(RFS_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(RFS_WERROR "Treat warnings as errors (on in CI)" OFF)
option(RFS_FUZZ "Build the libFuzzer targets (clang; see scripts/fuzz)" OFF)
set(RFS_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "The shared real datasets that tests and benchmarks read in place")

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

list(APPEND CMAKE_MODULE_PATH "${PROJECT_SOURCE_DIR}/cmake")
include(Dependencies)
include(RfsModule)

add_library(rfs_warnings INTERFACE)
target_compile_options(rfs_warnings INTERFACE -Wall -Wextra -Wpedantic -Wno-missing-field-initializers)
if(RFS_WERROR)
  target_compile_options(rfs_warnings INTERFACE -Werror)
endif()

if(RFS_BUILD_TESTS)
  enable_testing()
endif()

# Modules, lowest first: each may depend only on those above it (ARCHITECTURE.md section 3;
# scripts/check-includes enforces the same table on #include lines).
add_subdirectory(core)
# The viewer's files in the build tree (build/web/), which the server serves unless installed.
add_subdirectory(web)
foreach(module storage ingest slam fingerprint sim server cli)
  if(EXISTS "${PROJECT_SOURCE_DIR}/${module}/CMakeLists.txt")
    add_subdirectory(${module})
  endif()
endforeach()
if(RFS_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(RFS_BUILD_BENCH AND EXISTS "${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt")
  add_subdirectory(bench)
endif()

# Install rules and the Debian package (scripts/package).
include(Install)
include(Package)
