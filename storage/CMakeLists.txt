# The S3 object store's client: libcurl (SigV4 signing) and expat (its XML).
find_package(CURL REQUIRED)
find_package(EXPAT REQUIRED)

rfs_add_module(storage
  SOURCES
    data_dir.cc
    database.cc
    fingerprint_store.cc
    frame_store.cc
    internal/s3_xml.cc
    job_store.cc
    object_gc.cc
    postgres_database.cc
    postgres_error.cc
    run_store.cc
    s3_client.cc
    s3_frame_store.cc
    schema.cc
    sha256.cc
    sql_dialect.cc
    sqlite_database.cc
    store_copy.cc
    store_location.cc
    store_metrics.cc
    stream_tables.cc
    survey_store.cc
    token_store.cc
    upload_store.cc
  PUBLIC_DEPS rfs::core
  PRIVATE_DEPS OpenSSL::Crypto PostgreSQL::PostgreSQL SQLite::SQLite3 CURL::libcurl
               EXPAT::EXPAT)

rfs_add_tests(storage_test
  SOURCES
    data_dir_test.cc
    database_test.cc
    fingerprint_store_test.cc
    frame_store_test.cc
    job_store_test.cc
    object_gc_test.cc
    run_store_test.cc
    s3_client_test.cc
    s3_xml_test.cc
    schema_test.cc
    store_copy_test.cc
    store_location_test.cc
    sha256_test.cc
    stream_tables_test.cc
    survey_store_test.cc
    testing/frame_store_contract.cc
    token_store_test.cc
    upload_store_test.cc
    testing/postgres_server.cc
  DEPS rfs::storage PostgreSQL::PostgreSQL SQLite::SQLite3)

# The S3 store against a real S3 server (OpenStack Swift, started once per
# process by the test itself): one ctest for the binary, not one per TEST, so
# that Swift starts once.
if(RFS_BUILD_TESTS)
  add_library(rfs_storage_testing STATIC testing/swift_server.cc
    testing/postgres_server.cc)
  target_link_libraries(rfs_storage_testing PUBLIC rfs::storage rfs_testing
    PRIVATE CURL::libcurl PostgreSQL::PostgreSQL rfs_warnings)

  add_executable(s3_frame_store_test s3_frame_store_test.cc
    testing/frame_store_contract.cc)
  target_link_libraries(s3_frame_store_test PRIVATE rfs_storage_testing
    rfs::storage rfs_testing GTest::gtest GTest::gmock GTest::gtest_main
    rfs_warnings)
  add_test(NAME s3_frame_store_test COMMAND s3_frame_store_test)
endif()
