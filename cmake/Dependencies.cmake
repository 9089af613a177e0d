# Third-party packages as Debian 12 ships them (see ../shared/TOOLCHAIN.md for the quirks handled here).

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SQLite3 REQUIRED)
# libpq, for the PostgreSQL backend of storage/ (Debian: libpq-dev).
find_package(PostgreSQL REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 2 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(LibArchive 3.6 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)
# simdjson: the /locate body's fast path (server/fingerprints/fingerprint_api.cc).
find_package(simdjson 3 REQUIRED)
find_package(ZXing REQUIRED)
find_package(OpenCV 4.6 REQUIRED COMPONENTS core imgproc features2d calib3d objdetect video imgcodecs)
find_package(Ceres 2.1 REQUIRED)

# PCL: VTK's config breaks generation in a CXX-only project (VTK::mpi wants MPI::MPI_C) and PCL only
# needs it for visualisation. Components in PCL's own dependency order: PCLConfig 1.13 gives a
# component only the internal dependencies found before it.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(PCL 1.13 REQUIRED
             COMPONENTS common kdtree octree search sample_consensus filters io features surface registration)

# cpp-httplib has no CMake package on Debian and is a compiled library there; pkg-config carries the
# CPPHTTPLIB_*_SUPPORT defines that match the build, so they are never defined by hand.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
if(NOT TARGET httplib::httplib)
  add_library(httplib::httplib INTERFACE IMPORTED)
  target_link_libraries(httplib::httplib INTERFACE PkgConfig::HTTPLIB Threads::Threads)
endif()

# libsystemd: sd_notify readiness for Type=notify units and the journal sink (cli/service.cc).
pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
# toml++, used header-only (Debian also builds it as a library; the header alone needs no runtime
# package): the config file of `rfsurvey serve` (cli/config_file.cc).
find_path(TOMLPLUSPLUS_INCLUDE_DIR toml++/toml.h REQUIRED)

# GeographicLib: Debian's find module lives off the default module path and sets only variables.
find_package(GeographicLib CONFIG QUIET)
if(NOT TARGET GeographicLib::GeographicLib)
  list(APPEND CMAKE_MODULE_PATH /usr/share/cmake/geographiclib)
  find_package(GeographicLib MODULE REQUIRED)
  add_library(GeographicLib::GeographicLib UNKNOWN IMPORTED)
  set_target_properties(GeographicLib::GeographicLib PROPERTIES
    IMPORTED_LOCATION "${GeographicLib_LIBRARIES}"
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIRS}")
endif()

if(RFS_BUILD_TESTS)
  find_package(GTest REQUIRED)
  include(GoogleTest)
endif()
if(RFS_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
