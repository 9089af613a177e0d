# zlib reads the importers' gzip-compressed logs.
find_package(ZLIB REQUIRED)

rfs_add_module(ingest
  SOURCES
    bundle_reader.cc
    bundle_writer.cc
    ingest.cc
    importers/carmen.cc
    importers/dpslam_log.cc
    importers/fingerprint_dataset.cc
    importers/import_summary.cc
    importers/internal/associate.cc
    importers/internal/fields.cc
    importers/internal/import_writer.cc
    importers/internal/line_reader.cc
    importers/odometry_noise.cc
    importers/seven_scenes.cc
    importers/tinyslam_log.cc
    importers/tum.cc
    importers/uji_lib.cc
    importers/ujiindoorloc.cc
    internal/csv.cc
    internal/members.cc
    manifest.cc
    validation.cc
  PUBLIC_DEPS rfs::core rfs::storage
  PRIVATE_DEPS LibArchive::LibArchive nlohmann_json::nlohmann_json ZLIB::ZLIB)

# Test helpers other modules' tests and benchmarks reuse (synthetic surveys, hand-built tars).
add_library(rfs_ingest_testing STATIC
  testing/malformed_corpus.cc
  testing/synthetic_bundle.cc
  testing/tar_builder.cc)
target_link_libraries(rfs_ingest_testing PUBLIC rfs::ingest PRIVATE LibArchive::LibArchive rfs_warnings)

rfs_add_tests(ingest_test
  SOURCES
    bundle_corpus_test.cc
    bundle_test.cc
    ingest_test.cc
    stream_table_test.cc
    importers/carmen_test.cc
    importers/dpslam_log_test.cc
    importers/fingerprint_dataset_test.cc
    importers/internal/associate_test.cc
    importers/internal/line_reader_test.cc
    importers/seven_scenes_test.cc
    importers/tinyslam_log_test.cc
    importers/tum_test.cc
    importers/uji_lib_test.cc
    importers/ujiindoorloc_test.cc
    internal/csv_test.cc
    manifest_test.cc
  DEPS rfs::ingest rfs_ingest_testing rfs_storage_testing LibArchive::LibArchive ZLIB::ZLIB)
